"""BicycleParameters' ``<Name>Benchmark.txt`` files: the number forms, the handlebar/fork split,
the implied symbols and the measured bicycles shipped in ``models/``."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import ParameterError, load_model
from bicycle_mb.model.bicycleparameters_txt import SPLIT_KEYS, parse_number
from bicycle_mb.errors import ParameterWarning

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
RIGID_TXT = MODELS / "RigidBenchmark.txt"
#: BicycleParameters 1.5.2's own RigidBenchmark.txt (its package data), whose G and S do not add up to H.
RIGID_1_5_2 = ROOT / "tests" / "data" / "bicycleparameters-1.5.2" / "RigidBenchmark.txt"


def file_values(path: Path) -> dict[str, tuple[float, float]]:
    """``{key: (nominal, std)}`` read with the plain ``a+/-b`` split (the shipped files use only it)."""
    out = {}
    for line in path.read_text().splitlines():
        key, _, text = line.partition("=")
        nominal, _, std = text.partition("+/-")
        out[key.strip()] = (float(nominal), float(std))
    return out


# ---------------------------------------------------------------------------------------------
# Number forms.  The accepted texts are what uncertainties 3.2.3 prints for ufloat(n, s) with
# str(), repr() and format(x, ".2e"): each with the value, uncertainty and half a unit in the
# nominal's last printed digit it stands for.

PRINTED = {
    "str": ("9.10+/-0.20", 9.1, 0.2, 0.005),
    "repr": ("9.1+/-0.2", 9.1, 0.2, 0.05),
    "repr, many digits": ("0.4997+/-0.00218886827509", 0.4997, 0.00218886827509, 0.00005),
    "negative": ("-0.0778+/-0.00114", -0.0778, 0.00114, 0.00005),
    "zero uncertainty": ("9.1+/-0", 9.1, 0.0, 0.05),
    "zero": ("0.0+/-0", 0.0, 0.0, 0.05),
    "negative zero": ("-0.0+/-0", 0.0, 0.0, 0.05),
    "exponent in both": ("1e-05+/-1e-07", 1e-05, 1e-07, 0.5e-5),
    "uncertainty with exponent": ("0.0352+/-2.83090548638e-05", 0.0352, 2.83090548638e-05, 0.00005),
    "factored, e+00": ("(9.10+/-0.20)e+00", 9.1, 0.2, 0.005),
    "factored, e+08": ("(1.240+/-0.030)e+08", 1.240e8, 0.030e8, 0.0005e8),
    "factored, e-05": ("(1.000+/-0.010)e-05", 1.000e-5, 0.010e-5, 0.0005e-5),
    "factored, integer mantissa": ("(0+/-5)e+08", 0.0, 5e8, 0.5e8),
    "factored, negative": ("(-7.78+/-0.11)e-02", -7.78e-2, 0.11e-2, 0.005e-2),
    "integer uncertainty": ("10+/-20", 10.0, 20.0, 0.5),
    "format +": ("+9.1+/-0.2", 9.1, 0.2, 0.05),
    "spaces": ("9.1 +/- 0.2", 9.1, 0.2, 0.05),
    "no uncertainty": ("0.314159265358979323846", 0.314159265358979323846, None, 0.5e-21),
}


@pytest.mark.parametrize("case", list(PRINTED), ids=list(PRINTED))
def test_printed_forms_are_read(case):
    text, value, std, half = PRINTED[case]
    reading = parse_number(text)
    # value and std are the doubles nearest the decimal texts, so equal exactly; the half unit
    # is 0.5 * 10**k in floating point, within one rounding of the decimal.
    assert reading.value == value and reading.std == std, reading
    assert reading.half_unit == pytest.approx(half, rel=2 ** -52)


REFUSED = {
    "digit separator": ("9_1", "not a number in a form"),
    "two uncertainties": ("9.1+/-0.02+/-0.01", "not a number in a form"),
    "dangling +/-": ("9.1+/-", "not a number in a form"),
    "uncertainty only": ("+/-0.2", "not a number in a form"),
    "negative uncertainty": ("9.1+/--0.2", "not a number in a form"),
    "nan": ("nan", "not a number in a form"),
    "inf": ("inf", "not a number in a form"),
    "nan nominal": ("nan+/-0.1", "not a number in a form"),
    "nan uncertainty": ("9.1+/-nan", "not a number in a form"),
    "inf uncertainty": ("9.1+/-inf", "not a number in a form"),
    "shorthand": ("9.10(20)", "not a number in a form"),
    "pretty print": ("9.10\u00b10.20", "not a number in a form"),
    "LaTeX": (r"9.10 \pm 0.20", "not a number in a form"),
    "parentheses without exponent": ("(9.1+/-0.2)", "not a number in a form"),
    "exponent inside parentheses": ("(9.1e0+/-0.2)e+00", "not a number in a form"),
    "hexadecimal": ("0x1p3", "not a number in a form"),
    "non-ASCII digits": ("\u0669.\u0661", "not a number in a form"),
    "unit": ("9.1 kg", "not a number in a form"),
    "empty": ("", "not a number in a form"),
    "overflow": ("1e400", "too large for a double"),
    "factored overflow": ("(1.0+/-0.1)e+400", "too large for a double"),
    "uncertainty overflow": ("9.1+/-1e400", "too large for a double"),
    "underflow": ("1e-400", "underflows to 0"),
}


@pytest.mark.parametrize("case", list(REFUSED), ids=list(REFUSED))
def test_other_forms_are_refused(tmp_path, case):
    text, expected = REFUSED[case]
    with pytest.raises(ValueError, match=re.escape(expected)):
        parse_number(text)
    # In a file: the message names the file, the line, the key and the text.
    lines = CRESCENDO_LINES.copy()
    lines[2] = f"IByy = {text}"
    path = tmp_path / "BadBenchmark.txt"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        load_model(path)
    message = str(info.value)
    assert message.startswith(f"{path}: line 3: parameter IByy = {text.strip()!r} is ") and expected in message
    assert info.value.key == "IByy"


CRESCENDO_LINES = (MODELS / "CrescendoBenchmark.txt").read_text().splitlines()


def test_key_must_be_a_name(tmp_path):
    path = tmp_path / "BadBenchmark.txt"
    path.write_text("w = 1.02\nm B = 85\n")
    with pytest.raises(ParameterError, match=r"line 2: 'm B' is not a parameter name"):
        load_model(path)


# ---------------------------------------------------------------------------------------------
# The handlebar (G) and fork (S) split


def test_rigid_split_is_accepted_and_h_used():
    values = file_values(RIGID_TXT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Rigid's inertias obey the triangle inequality
        rigid = load_model(RIGID_TXT)
    for key in SPLIT_KEYS["H"]:
        assert getattr(rigid, key) == values[key][0], key
    # Its G and S combine into its H to the 12 digits printed (computed here independently):
    mG, mS = values["mG"][0], values["mS"][0]
    xH = (mG * values["xG"][0] + mS * values["xS"][0]) / (mG + mS)
    zH = (mG * values["zG"][0] + mS * values["zS"][0]) / (mG + mS)
    IHyy = sum(values[f"I{p}yy"][0] + values["m" + p][0] * ((values["x" + p][0] - xH) ** 2
                                                              + (values["z" + p][0] - zH) ** 2) for p in "GS")
    assert abs(xH - rigid.xH) < 1e-11 and abs(zH - rigid.zH) < 1e-11 and abs(IHyy - rigid.IHyy) < 1e-11


def test_bicycleparameters_1_5_2_rigid_is_refused():
    """The Rigid file in BicycleParameters 1.5.2 gives mG = 3.6 and mS = 2.1 but mH = 5.4: the
    0.3 kg difference is six times the 0.05 kg that rounding to one decimal can explain in each
    of the three numbers."""
    with pytest.raises(ParameterError) as info:
        load_model(RIGID_1_5_2)
    message = str(info.value)
    assert info.value.key == "mH" and info.value.value == 5.4
    assert "mH = 5.4 does not match the handlebar mG and fork mS" in message and "combined mH = 5.7" in message
    # tolerance: 0.05 for mH + 0.05 for each of mG and mS, plus round-off.
    assert re.search(r"more than the 0\.15\d* the file's printed precision allows", message), message


def _split_file(tmp_path, values: dict[str, float], decimals: int) -> Path:
    lines = [f"{k} = {round(v, decimals):.{decimals}f}+/-0.001" for k, v in values.items()]
    path = tmp_path / "SplitBenchmark.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("decimals", [2, 3, 4, 6])
def test_split_rounded_independently_is_accepted(tmp_path, decimals):
    """A writer that computes H from G and S at full precision and then prints every number
    rounded to ``decimals`` must be accepted: the tolerance is the worst case of that rounding."""
    exact = {k: v for k, (v, _) in file_values(RIGID_TXT).items()}
    rng = np.random.default_rng(7)
    for _ in range(20):
        values = dict(exact)
        for k in SPLIT_KEYS["G"] + SPLIT_KEYS["S"]:  # other splits, as exact numbers
            values[k] *= 1 + rng.uniform(-0.2, 0.2)
        mG, mS = values["mG"], values["mS"]
        values["mH"] = mG + mS
        values["xH"] = (mG * values["xG"] + mS * values["xS"]) / (mG + mS)
        values["zH"] = (mG * values["zG"] + mS * values["zS"]) / (mG + mS)
        I = np.zeros((3, 3))
        for p in "GS":
            d = np.array([values["x" + p] - values["xH"], 0.0, values["z" + p] - values["zH"]])
            Ip = np.array([[values[f"I{p}xx"], 0, values[f"I{p}xz"]], [0, values[f"I{p}yy"], 0],
                           [values[f"I{p}xz"], 0, values[f"I{p}zz"]]])
            I += Ip + values["m" + p] * (d @ d * np.eye(3) - np.outer(d, d))
        values.update(IHxx=I[0, 0], IHxz=I[0, 2], IHyy=I[1, 1], IHzz=I[2, 2])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ParameterWarning)  # random inertias may break the triangle rule
            split = load_model(_split_file(tmp_path, values, decimals))
        assert split.mH == round(values["mH"], decimals)


@pytest.mark.parametrize("key, change", [("mH", 0.01), ("xH", 0.005), ("zH", -0.005), ("IHxx", 0.002),
                                         ("IHxz", 0.002), ("IHyy", -0.002), ("IHzz", 0.002)],
                         ids=lambda x: str(x))
def test_split_mismatch_is_refused(tmp_path, key, change):
    """Rigid printed to 4 decimals, one H value moved by 20 to 100 units of the last digit: far
    beyond what the rounding of the about ten inputs it depends on can explain (a few units)."""
    values = {k: v for k, (v, _) in file_values(RIGID_TXT).items()}
    assert load_model(_split_file(tmp_path, values, 4)).mH == 5.4  # unchanged, it is accepted
    values[key] += change
    with pytest.raises(ParameterError, match=f"parameter {key} = .* does not match") as info:
        load_model(_split_file(tmp_path, values, 4))
    assert info.value.key == key


def test_split_incomplete_is_refused(tmp_path):
    lines = [line for line in RIGID_TXT.read_text().splitlines() if not line.startswith("zS")]
    path = tmp_path / "PartBenchmark.txt"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParameterError, match="splits the front frame .* but lacks zS") as info:
        load_model(path)
    assert info.value.key == "zS"


def test_split_values_are_range_checked(tmp_path):
    path = tmp_path / "NegativeBenchmark.txt"
    path.write_text(RIGID_TXT.read_text().replace("mS = 2.05+/-0.01", "mS = -2.05+/-0.01"))
    with pytest.raises(ParameterError, match=r"parameter mS = -2.05 kg is outside its valid range \[0, 1e\+30\] kg"):
        load_model(path)


def test_redundant_symbols_are_accepted_when_implied(tmp_path):
    """Silver adds IRzz, IFzz, yB, yH: the Whipple model implies them (symmetric wheels, laterally
    symmetric frame), so they load when they agree and are refused, naming key and value, when not."""
    silver = load_model(MODELS / "SilverBenchmark.txt")
    assert silver.IRxx == 0.078 and silver.IFxx == 0.081 and silver.mB == 12.1
    text = (MODELS / "SilverBenchmark.txt").read_text()
    bad = tmp_path / "LopsidedBenchmark.txt"
    bad.write_text(text.replace("IRzz = 0.078+/-0.0", "IRzz = 0.09+/-0.0"))
    with pytest.raises(ParameterError) as info:
        load_model(bad)
    assert "LopsidedBenchmark.txt" in str(info.value) and "IRzz = 0.09" in str(info.value)
    bad.write_text(text.replace("yB = 0.0+/-0.0", "yB = 0.01+/-0.0"))
    with pytest.raises(ParameterError, match="yB = 0.01"):
        load_model(bad)


# ---------------------------------------------------------------------------------------------
# Measured bicycles whose inertias break the triangle inequality: they run, with a warning.


def _sigma(values, gradient):
    return math.sqrt(sum((g * values[k][1]) ** 2 for k, g in gradient.items()))


def _in_plane_margin(values, b):
    """Iyy - (p+ - p-), p+- the in-plane principal moments, and its gradient."""
    xx, xz, yy, zz = (values[f"I{b}{a}"][0] for a in ("xx", "xz", "yy", "zz"))
    d = math.sqrt((xx - zz) ** 2 + 4 * xz ** 2)
    return yy - d, {f"I{b}yy": 1, f"I{b}xx": -(xx - zz) / d, f"I{b}zz": (xx - zz) / d, f"I{b}xz": -4 * xz / d}


def test_browser_rear_frame():
    v = file_values(MODELS / "BrowserBenchmark.txt")
    margin = v["IBxx"][0] + v["IBzz"][0] - v["IByy"][0]  # 0.5296 + 0.7568 - 1.3164 = -0.03
    ratio = -margin / _sigma(v, {"IBxx": 1, "IBzz": 1, "IByy": -1})
    assert margin == pytest.approx(-0.03, abs=1e-12) and ratio > 1
    with pytest.warns(ParameterWarning) as record:
        load_model(MODELS / "BrowserBenchmark.txt")
    (message,) = [str(w.message) for w in record]
    assert "rear frame B breaks the triangle inequality" in message and "by 0.03 kg m^2" in message
    assert f"{ratio:.3g} standard deviations, outside the uncertainties" in message


@pytest.mark.parametrize("name, within", [("Yellow", True), ("Yellowrev", False)])
def test_yellow_front_frames(name, within):
    v = file_values(MODELS / f"{name}Benchmark.txt")
    margin, gradient = _in_plane_margin(v, "H")
    ratio = -margin / _sigma(v, gradient)
    assert margin < 0 and (ratio <= 1) == within
    with pytest.warns(ParameterWarning) as record:
        load_model(MODELS / f"{name}Benchmark.txt")
    (message,) = [str(w.message) for w in record]
    assert "front frame H breaks the triangle inequality" in message and f"by {-margin:.4g} kg m^2" in message
    verdict = "within" if within else "outside"
    assert f"{ratio:.3g} standard deviations, {verdict} the uncertainties" in message


@pytest.mark.parametrize("name", ["Crescendo", "Fisher", "Pista", "Silver", "Rigid"])
def test_other_measured_bicycles_load_without_warnings(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_model(MODELS / f"{name}Benchmark.txt").name == name
