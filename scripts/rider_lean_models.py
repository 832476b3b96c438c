"""Write the shipped leaning-rider models from Moore's measured parameter set, read from BicycleParameters.

Moore (2012, "Human control of a bicycle", UC Davis dissertation, chapter "Extensions of the Whipple
model", section "Leaning rider extension") adds to the Whipple bicycle an upper body G (torso, arms,
head) on a hinge in the rear frame C.  BicycleParameters 1.5 ships his parameter set for the rider
Jason on the Batavus Browser (``bicycleparameters.parameter_dicts.mooreriderlean2012_browser_jason``)
and the linear model built from it (``bicycleparameters.models.MooreRiderLean2012Model``).  This script
translates that set once into this project's model file (the benchmark's 26 symbols for the bicycle
with the rider's legs on the rear frame, plus one ``[[bodies]]`` entry for the upper body), so that
the derivation can be rerun and reviewed::

    python scripts/rider_lean_models.py          # (re)writes the two files in models/
    python scripts/rider_lean_models.py --check  # exit 1 if the shipped files differ from what it writes

Moore's parameterization (his Whipple chapter and the leaning-rider section), all at the nominal
configuration (upright, steer zero, rear frame pitched by the steer-axis tilt ``lam``):

* The rear frame's axes ``c1, c2, c3`` are the paper's ``x, y, z`` turned by ``lam`` about ``y``, so
  ``c3`` lies along the steer axis, pointing down: ``c1 = (cos lam, 0, -sin lam)``,
  ``c3 = (sin lam, 0, cos lam)``.
* Rear wheel centre ``d_o = (0, 0, -rr)``; front wheel centre ``f_o = d_o + (d1 + d3) c1 + d2 c3``
  (``d1``, ``d3`` the offsets of the wheel centres from the steer axis, ``d2`` along it).  ``lam`` is the
  pitch at which ``f_o`` is at height ``rf``: ``(d1 + d3) sin lam - d2 cos lam = rf - rr``, solved in
  closed form below.  The wheelbase is ``x`` of ``f_o``; the trail is where the steer axis (through
  ``d_o + d1 c1`` along ``c3``) meets the ground, less the wheelbase.
* Mass centres: the rear frame C at ``d_o + l1 c1 + l2 c3``, the front frame E at ``f_o + l3 c1 + l4 c3``.
* Inertias (about the mass centres) in the rear frame's axes ``c``: ``ic11, ic22, ic33, ic31``,
  ``ie..``; turned into the paper's axes by ``R I R^T`` with ``R = [c1 c2 c3]``.  The wheels' ``id11``,
  ``id22`` (``if..``) are the benchmark's ``IRxx``, ``IRyy`` (``IFxx``, ``IFyy``).
* The upper body's hinge is the horizontal line at ``d4`` below the rear wheel centre, along ``x``
  (Moore's ``^C R^G``: its ``g1`` is ``cos lam c1 + sin lam c3 = x``); his lean ``q9`` turns the body
  about ``g1`` by the right-hand rule, which is this project's angle about ``axis = [1, 0, 0]``.  Its
  mass centre is at ``l5 g1 + l6 g3`` from the hinge point, its inertia ``ig11, ig22, ig33, ig31`` in
  ``g`` (the paper's axes in the nominal configuration).  The passive torque is ``-k9 q9 - c9 u9``.

Two files are written: the free upper body (Moore's set, ``k9 = c9 = 0``) and the passive rider with
the hip stiffness and damping Moore takes from de Lorenzo and Hubbard (1996) for a relaxed rider,
``k9 = 128 N m/rad`` and ``c9 = 50 N m s/rad``.  ``tests/test_rider_lean.py`` checks that the shipped
files are what this script writes and that their lateral state matrices are
``MooreRiderLean2012Model``'s.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

MODELS = Path(__file__).resolve().parent.parent / "models"

#: The passive hip of a relaxed rider (de Lorenzo & Hubbard 1996, as used in Moore 2012).
PASSIVE_STIFFNESS = 128.0
PASSIVE_DAMPING = 50.0

SOURCE = ("Moore (2012), Human control of a bicycle, PhD dissertation, UC Davis, ch. Extensions of the Whipple "
          "model, Leaning rider extension; parameter set mooreriderlean2012_browser_jason of BicycleParameters "
          "{version} (rider Jason on the Batavus Browser), translated by scripts/rider_lean_models.py")
PASSIVE_SOURCE = (SOURCE + "; hip stiffness k9 = 128 N m/rad and damping c9 = 50 N m s/rad of a relaxed rider "
                  "from de Lorenzo & Hubbard (1996) as used by Moore (2012)")


def _rotated(R, i11: float, i22: float, i33: float, i31: float) -> list[list[float]]:
    """``R I R^T`` for the laterally symmetric inertia ``I`` given in the axes that are ``R``'s columns."""
    inertia = [[i11, 0.0, i31], [0.0, i22, 0.0], [i31, 0.0, i33]]
    RI = [[sum(R[i][k] * inertia[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return [[sum(RI[i][k] * R[j][k] for k in range(3)) for j in range(3)] for i in range(3)]


def translate(moore: dict) -> tuple[dict, dict]:
    """Moore's leaning-rider parameters as this project's ``[parameters]`` (the 26 symbols) and the
    upper body's ``[[bodies]]`` table (module docstring)."""
    rr, rf, d1, d2, d3 = (moore[k] for k in ("rr", "rf", "d1", "d2", "d3"))
    # (d1 + d3) sin lam - d2 cos lam = R sin(lam - phi) with R, phi below.
    a, b = d1 + d3, d2
    lam = math.atan2(b, a) + math.asin((rf - rr) / math.hypot(a, b))
    s, c = math.sin(lam), math.cos(lam)
    c1, c3 = (c, 0.0, -s), (s, 0.0, c)
    R = [[c1[0], 0.0, c3[0]], [0.0, 1.0, 0.0], [c1[2], 0.0, c3[2]]]

    def point(origin, along_c1, along_c3):
        return tuple(origin[i] + along_c1 * c1[i] + along_c3 * c3[i] for i in range(3))

    rear_centre = (0.0, 0.0, -rr)
    front_centre = point(rear_centre, d1 + d3, d2)
    axis_point = point(rear_centre, d1, 0.0)
    along = -axis_point[2] / c3[2]
    trail = axis_point[0] + along * c3[0] - front_centre[0]
    rear_frame = point(rear_centre, moore["l1"], moore["l2"])
    front_frame = point(front_centre, moore["l3"], moore["l4"])
    IB = _rotated(R, moore["ic11"], moore["ic22"], moore["ic33"], moore["ic31"])
    IH = _rotated(R, moore["ie11"], moore["ie22"], moore["ie33"], moore["ie31"])
    parameters = {
        "w": front_centre[0], "c": trail, "lam": lam, "g": moore["g"],
        "rR": rr, "mR": moore["md"], "IRxx": moore["id11"], "IRyy": moore["id22"],
        "xB": rear_frame[0], "zB": rear_frame[2], "mB": moore["mc"],
        "IBxx": IB[0][0], "IBxz": IB[0][2], "IByy": IB[1][1], "IBzz": IB[2][2],
        "xH": front_frame[0], "zH": front_frame[2], "mH": moore["me"],
        "IHxx": IH[0][0], "IHxz": IH[0][2], "IHyy": IH[1][1], "IHzz": IH[2][2],
        "rF": rf, "mF": moore["mf"], "IFxx": moore["if11"], "IFyy": moore["if22"],
    }
    hinge_z = -rr + moore["d4"]
    upper_body = {
        "name": "upper_body", "attached_to": "rear_frame", "joint": "revolute",
        "axis": [1.0, 0.0, 0.0], "point": [0.0, 0.0, hinge_z],
        "stiffness": moore["k9"], "damping": moore["c9"],
        "mass": moore["mg"], "mass_centre": [moore["l5"], 0.0, hinge_z + moore["l6"]],
        "inertia": {"xx": moore["ig11"], "yy": moore["ig22"], "zz": moore["ig33"], "xz": moore["ig31"]},
    }
    return parameters, upper_body


def _number(x: float) -> str:
    return repr(float(x))


def model_text(name: str, description: str, source: str, parameters: dict, body: dict) -> str:
    """The model file (TOML) of one leaning-rider bicycle."""
    lines = [
        "# Written by scripts/rider_lean_models.py from BicycleParameters; do not edit by hand, rerun the script.",
        "# SI units; axes as in the paper: x forward, y right, z down, origin at the rear contact point.",
        "# B is the rear frame with the rider's legs (Moore's C); the upper body leans on its own joint.",
        "", "[meta]", f'name = "{name}"', f'source = "{source}"',
        f'description = "{description}"', "", "[parameters]",
    ]
    lines += [f"{k} = {_number(v)}" for k, v in parameters.items()]
    lines += ["", "[[bodies]]"]
    for key in ("name", "attached_to", "joint"):
        lines.append(f'{key} = "{body[key]}"')
    for key in ("axis", "point"):
        lines.append(f"{key} = [{', '.join(_number(x) for x in body[key])}]")
    for key in ("stiffness", "damping", "mass"):
        lines.append(f"{key} = {_number(body[key])}")
    lines.append(f"mass_centre = [{', '.join(_number(x) for x in body['mass_centre'])}]")
    inertia = ", ".join(f"{k} = {_number(v)}" for k, v in body["inertia"].items())
    lines.append(f"inertia = {{ {inertia} }}")
    return "\n".join(lines) + "\n"


def model_texts() -> dict[str, str]:
    """File name -> text of each shipped leaning-rider model, from the installed BicycleParameters."""
    import bicycleparameters
    from bicycleparameters.parameter_dicts import mooreriderlean2012_browser_jason as moore

    version = bicycleparameters.__version__
    parameters, free = translate(moore)
    passive = dict(free, stiffness=PASSIVE_STIFFNESS, damping=PASSIVE_DAMPING)
    return {
        "moore2012_browser_jason_rider_lean.toml": model_text(
            "moore2012_browser_jason_rider_lean",
            "Batavus Browser with rider Jason whose upper body leans freely on a hinge in the rear frame",
            SOURCE.format(version=version), parameters, free),
        "moore2012_browser_jason_rider_lean_passive.toml": model_text(
            "moore2012_browser_jason_rider_lean_passive",
            "Batavus Browser with rider Jason whose upper body leans on a passive (sprung, damped) hip",
            PASSIVE_SOURCE.format(version=version), parameters, passive),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the shipped files instead of writing")
    parser.add_argument("--out", type=Path, default=MODELS, help="folder to write to (default: models/)")
    args = parser.parse_args(argv)
    status = 0
    for name, text in model_texts().items():
        path = args.out / name
        if args.check:
            if not path.exists() or path.read_text() != text:
                print(f"{path}: differs from what {Path(__file__).name} writes", file=sys.stderr)
                status = 1
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return status


if __name__ == "__main__":
    sys.exit(main())
