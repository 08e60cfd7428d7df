"""Robustness sweeps (``quadsim sweep``): one scenario, several controllers, many draws of the model mismatch.

A sweep file (TOML, see the README's "Sweeps") names a scenario, the controllers, how many samples, and the
distributions of the parameters that vary. Sample i's parameters are drawn from a generator seeded with
(sweep seed, i), and its flight's noise seed is derived from the same pair, so a sample is the same whatever the
number of workers or the order in which they finish; every controller flies the same samples.

Rows (one per sample and controller) are appended to ``rows.csv`` as they arrive, which is also the checkpoint:
an interrupted sweep keeps them, and ``--resume`` flies only what is missing.

The modules, in the order a sweep uses them: ``spec`` (the file's schema, read and checked), ``plan`` (the
samples, their scenarios and the flights to fly), ``run`` (flying them, on a pool or a cluster), ``output``
(rows.csv, the summary and its tables).
"""
