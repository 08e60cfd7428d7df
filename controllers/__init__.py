"""Controllers designed on quadsim's derived models (never on MuJoCo internals)."""
