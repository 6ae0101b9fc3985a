"""Published DH tables of arms the closed forms do not cover (offset wrists), and of the KR 16-2,
PUMA 560 and UR5 for the table-to-URDF checks. Lengths in metres, angles in radians.

Sources (each table as published; where a value is uncertain it says so):

* UFactory xArm 6: standard DH of UFactory's "Kinematic and Dynamic Parameters of xArm 6"
  (xArm-Developer/ufactory_docs, support_articles/developer/kinematic-and-dynamic-parameters):
  a2 = sqrt(284.5^2 + 53.5^2) mm, T2/T3 offsets -/+ atan(284.5/53.5). Offset wrist: a5 = 76 mm.
* Kinova Jaco (6 DOF, 60 deg non-spherical wrist): Kinova's "DH Parameters of Jaco" v1.0.8
  (2013) as transcribed in the Robotics Toolbox for MATLAB's ``mdl_jaco`` (D4 = D5 = 0.0743,
  D6 = 0.1687; Kinova's later Jaco 2 j2n6s300 documents give 0.0741/0.0741/0.1600).
* ABB GoFa CRB 15000 (5 kg): modified DH as listed by the ``robotkinematicscatalogue`` package
  (``ABB_CRB_15000``), after ABB's TechNote "Kinematic and dynamic parameters of GoFa 5"; not
  checked against ABB's document itself.
* PUMA 560: standard DH of Paul and Zhang (1986) in Corke's Robotics Toolbox (``mdl_puma560``);
  modified DH of Craig's "Introduction to Robotics" (3rd ed., Table 3.4, with a2 = 0.4318,
  a3 = 0.0203, d3 = 0.15005, d4 = 0.4318 as in Corke's table).
* UR5: Universal Robots' published DH (d1 0.089159, a2 -0.425, a3 -0.39225, d4 0.10915,
  d5 0.09465, d6 0.0823).
* KR 16-2: derived here from ``reference/kr16_2.md`` (README, "Robots from DH tables").
"""

from __future__ import annotations

import math

import numpy as np

P2 = math.pi / 2

#: name -> dict(a, alpha, d, theta, convention)
DH_ARMS: dict[str, dict] = {
    "xarm6": dict(a=[0.0, 0.28948866, 0.0775, 0.0, 0.076, 0.0], alpha=[-P2, 0.0, -P2, P2, -P2, 0.0],
                  d=[0.267, 0.0, 0.0, 0.3425, 0.0, 0.097], theta=[0.0, -1.3849179, 1.3849179, 0.0, 0.0, 0.0],
                  convention="standard"),
    "gofa5": dict(a=[0.0, 0.0, 0.444, 0.110, 0.0, 0.080], alpha=[0.0, -P2, 0.0, -P2, P2, -P2],
                  d=[0.265, 0.0, 0.0, 0.470, 0.0, 0.101], theta=[0.0, -P2, 0.0, 0.0, 0.0, math.pi],
                  convention="modified"),
}


def _jaco() -> dict:
    D1, D2, D3, D4, D5, D6, e2 = 0.2755, 0.4100, 0.2073, 0.0743, 0.0743, 0.1687, 0.0098
    aa = math.radians(30.0)
    sa, s2a = math.sin(aa), math.sin(2 * aa)
    d4b, d5b, d6b = D3 + sa / s2a * D4, sa / s2a * D4 + sa / s2a * D5, sa / s2a * D5 + D6
    return dict(a=[0.0, D2, 0.0, 0.0, 0.0, 0.0], alpha=[P2, math.pi, P2, 2 * aa, 2 * aa, math.pi],
                d=[D1, 0.0, -e2, -d4b, -d5b, -d6b], theta=[0.0] * 6, convention="standard")


DH_ARMS["jaco"] = _jaco()

#: The three offset-wrist arms of the tests and the benchmark.
OFFSET_WRIST = ("xarm6", "jaco", "gofa5")

PUMA560_STANDARD = dict(a=[0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0], alpha=[P2, 0.0, -P2, P2, -P2, 0.0],
                        d=[0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0], theta=[0.0] * 6, convention="standard")
PUMA560_MODIFIED = dict(a=[0.0, 0.0, 0.4318, 0.0203, 0.0, 0.0], alpha=[0.0, -P2, 0.0, -P2, P2, -P2],
                        d=[0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0], theta=[0.0] * 6, convention="modified")


def random_dh(rng: np.random.Generator) -> dict:
    """A random 6R DH table: link lengths and offsets 0.05-1 m (random signs for d), random twists."""
    return dict(a=rng.uniform(0.05, 1.0, 6), alpha=rng.uniform(-np.pi, np.pi, 6),
                d=rng.uniform(0.05, 1.0, 6) * rng.choice([-1.0, 1.0], 6), theta=rng.uniform(-np.pi, np.pi, 6),
                convention="standard")
