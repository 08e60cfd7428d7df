"""Vehicle files a user would write from the shipped ones, for the tests that fly more than the catalogue.

* ``x_layout_hummingbird``: the Hummingbird with its rotors moved onto the diagonals (the plus layout turned by
  45 degrees about body z; rotors 1 and 3, 2 and 4 still opposite pairs with the same spins).
* ``hand_scaled_crazyflie``: the Hummingbird's file scaled by hand to a Crazyflie-sized plus quadrotor with the
  numbers of gym-pybullet-drones' ``assets/cf2p.urdf`` (Panerati et al. 2021): 27 g, arm 39.7 mm, inertia
  2.3951e-5 / 2.3951e-5 / 3.2347e-5 kg m^2, kf = 3.16e-10 N/rpm^2, km = 7.94e-12 N m/rpm^2, thrust-to-weight
  2.25, propeller radius 23.1348 mm. Every length of the frame is scaled by 39.7 / 170.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from quadsim.sim.world import resolve_model

RPM = 2.0 * math.pi / 60.0
"""rad/s per rpm."""
CF2P = {"mass": 0.027, "arm": 0.0397, "inertia": (2.3951e-5, 2.3951e-5, 3.2347e-5), "kf": 3.16e-10, "km": 7.94e-12,
        "thrust_to_weight": 2.25, "prop_radius": 0.0231348}
"""gym-pybullet-drones' cf2p.urdf: kg, m, kg m^2, N/rpm^2, N m/rpm^2, 1, m."""


def _numbers(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def _text(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def x_layout_hummingbird(folder: Path) -> Path:
    """The shipped Hummingbird with its four rotors (sites and discs) turned 45 degrees about body z."""
    return turned_hummingbird(folder, 45.0, "hummingbird_x.xml")


def turned_hummingbird(folder: Path, degrees: float, name: str = "") -> Path:
    """The shipped Hummingbird with its four rotors (sites and discs) turned ``degrees`` about body z."""
    tree = ET.parse(resolve_model("hummingbird"))
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    for element in tree.getroot().iter():
        if element.tag in ("site", "geom") and element.get("name", "").startswith("rotor"):
            x, y, z = _numbers(element.get("pos", "0 0 0"))
            element.set("pos", _text((c * x - s * y, s * x + c * y, z)))
    path = folder / (name or f"hummingbird_turned_{degrees:g}.xml")
    tree.write(path)
    return path


def hand_scaled_crazyflie(folder: Path) -> Path:
    """The shipped Hummingbird file scaled to cf2p.urdf's Crazyflie (plus layout, quadsim's rotor order)."""
    tree = ET.parse(resolve_model("hummingbird"))
    root = tree.getroot()
    k = CF2P["arm"] / 0.17
    thrust_max = CF2P["thrust_to_weight"] * CF2P["mass"] * 9.81 / 4.0
    yaw = CF2P["km"] / CF2P["kf"]
    for element in root.iter():
        if element.tag in ("geom", "site"):
            for key in ("pos", "fromto", "size"):
                if element.get(key) is not None:
                    element.set(key, _text(k * v for v in _numbers(element.get(key))))
        if element.tag == "default" and element.get("class") == "rotor_disc":
            geom = element.find("geom")
            geom.set("size", _text((CF2P["prop_radius"], 0.0005)))
        if element.tag == "inertial":
            element.set("mass", repr(CF2P["mass"]))
            element.set("diaginertia", _text(CF2P["inertia"]))
        if element.tag == "motor":
            sign = math.copysign(1.0, _numbers(element.get("gear"))[5])
            element.set("gear", _text((0, 0, 1, 0, 0, sign * yaw)))
            element.set("ctrlrange", _text((0.0, thrust_max)))
        if element.tag == "numeric" and element.get("name") == "motor_constant":
            element.set("data", repr(CF2P["kf"] / RPM**2))
        if element.tag == "key":
            element.set("ctrl", _text([CF2P["mass"] * 9.81 / 4.0] * 4))
    for geom in root.iter("geom"):  # rotor discs: the propeller radius, not a scaled Hummingbird rotor
        if geom.get("name", "").endswith("_disc"):
            geom.set("size", _text((CF2P["prop_radius"], 0.0005)))
    path = folder / "cf2p_scaled.xml"
    tree.write(path)
    return path
