"""Parameter files and their validation: every error names the file, the key and the value."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import BicycleError, BicycleParameters, ParameterError, load_model
from bicycle_mb.errors import ParameterWarning
from bicycle_mb.model.parameters import PARAMETER_NAMES, validate
from bicycle_mb.model.parameters import benchmark_parameters as embedded_benchmark

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK_TOML = MODELS / "meijaard2007_benchmark.toml"
SIMPLIFIED_TOML = MODELS / "meijaard2007_simplified.toml"
CRESCENDO_TXT = MODELS / "CrescendoBenchmark.txt"


def toml_value(x) -> str:
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def write_model(tmp_path: Path, changes: dict | None = None, remove: tuple = (), name: str = "bike.toml") -> Path:
    """The benchmark's parameters with ``changes`` (new keys allowed) and keys removed, as TOML."""
    values = {**load_model(BENCHMARK_TOML).as_dict(), **(changes or {})}
    lines = ["[meta]", 'name = "test_bike"', "", "[parameters]"]
    lines += [f"{k} = {toml_value(v)}" for k, v in values.items() if k not in remove]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def assert_error(path: Path, key: str, value_text: str | None, match: str | None = None) -> ParameterError:
    """Loading ``path`` fails with a message naming the file, the key and the value."""
    with pytest.raises(ParameterError) as info:
        load_model(path)
    message = str(info.value)
    assert str(path) in message, message
    assert key in message, message
    if value_text is not None:
        assert value_text in message, message
    if match is not None:
        assert match in message, message
    assert info.value.source == str(path) and info.value.key == key
    return info.value


# ---------------------------------------------------------------------------------------------
# The model files


def test_benchmark_file(benchmark_parameters):
    p = benchmark_parameters
    assert p.name == "meijaard2007_benchmark" and p.path == str(BENCHMARK_TOML)
    assert p.lam == math.pi / 10  # the nearest double, as the file says
    assert (p.w, p.c, p.g, p.mB, p.IBxz, p.IHxz) == (1.02, 0.08, 9.81, 85.0, 2.4, -0.00756)
    assert p.total_mass == 94.0


def test_embedded_benchmark_equals_the_file():
    # Two copies of the same data must not drift apart.
    assert embedded_benchmark() == load_model(BENCHMARK_TOML)


def test_zero_masses_and_inertias_are_valid(simplified_parameters):
    # The simplified benchmark: massless front frame, point-mass rear frame.
    p = simplified_parameters
    assert p.mH == 0.0 and p.IHxx == p.IHxz == p.IHyy == p.IHzz == 0.0
    assert p.IBxx == p.IBxz == p.IByy == p.IBzz == 0.0
    # Planar wheels are exactly on the triangle inequality (Iyy = 2 Ixx).
    assert p.IRyy == 2 * p.IRxx and p.IFyy == 2 * p.IFxx


def test_inertia_tensors(benchmark_parameters):
    p = benchmark_parameters
    np.testing.assert_array_equal(p.inertia_rear_frame(), [[9.2, 0, 2.4], [0, 11.0, 0], [2.4, 0, 2.8]])
    np.testing.assert_array_equal(p.inertia_front_frame(), [[0.05892, 0, -0.00756], [0, 0.06, 0],
                                                            [-0.00756, 0, 0.00708]])
    np.testing.assert_array_equal(p.inertia_rear_wheel(), np.diag([0.0603, 0.12, 0.0603]))
    np.testing.assert_array_equal(p.inertia_front_wheel(), np.diag([0.1405, 0.28, 0.1405]))


def test_crescendo_txt_takes_nominal_values():
    p = load_model(CRESCENDO_TXT)
    assert p.name == "Crescendo" and p.path == str(CRESCENDO_TXT)
    # Spot checks, read off the file (value+/-uncertainty: the value).
    assert (p.w, p.lam, p.mB, p.IHxz, p.zB, p.g) == (1.101, 0.366519142919, 9.1, -0.0778, -0.526, 9.81)
    # All 26: the text before "+/-" of each line.
    expected = {}
    for line in CRESCENDO_TXT.read_text().splitlines():
        if line.strip():
            key, _, value = line.partition("=")
            expected[key.strip()] = float(value.split("+/-")[0])
    assert set(expected) == set(PARAMETER_NAMES)
    assert p.as_dict() == {k: expected[k] for k in PARAMETER_NAMES}


def test_txt_file_written_here(tmp_path, benchmark_parameters):
    # BicycleParameters format: comments, blank lines, with and without uncertainties.
    lines = ["# benchmark bicycle, BicycleParameters format", ""]
    for i, (k, v) in enumerate(benchmark_parameters.as_dict().items()):
        lines.append(f"{k} = {v!r}+/-0.001" if i % 2 else f"{k}={v!r}")
    path = tmp_path / "TestBenchmark.txt"
    path.write_text("\n".join(lines) + "\n")
    p = load_model(path)
    assert p.name == "Test"
    assert p == benchmark_parameters


def test_toml_and_txt_loaders_agree(tmp_path):
    values = load_model(CRESCENDO_TXT).as_dict()
    toml_path = tmp_path / "crescendo.toml"
    toml_path.write_text("[parameters]\n" + "".join(f"{k} = {v!r}\n" for k, v in values.items()))
    txt_path = tmp_path / "CrescendoBenchmark.txt"
    txt_path.write_text("".join(f"{k} = {v!r}+/-0.01\n" for k, v in values.items()))
    from_toml, from_txt = load_model(toml_path), load_model(txt_path)
    assert from_toml == from_txt
    assert from_toml.as_dict() == from_txt.as_dict() == load_model(CRESCENDO_TXT).as_dict()
    # BicycleParameters equality compares the 26 numbers only, not name or path.
    assert from_toml.name != from_txt.name


def test_toml_integers_are_floats(tmp_path):
    p = load_model(write_model(tmp_path, {"mB": 85, "IByy": 11}))
    assert type(p.mB) is float and p.mB == 85.0 and type(p.IByy) is float


def test_replace_validates(benchmark_parameters):
    assert benchmark_parameters.replace(mB=80.0).mB == 80.0
    with pytest.raises(ParameterError, match="mB = -1.0"):
        benchmark_parameters.replace(mB=-1.0)


def test_direct_construction_validates(benchmark_parameters):
    values = benchmark_parameters.as_dict() | {"rF": 0.0}
    with pytest.raises(ParameterError, match=r"parameter rF = 0.0 m is outside its valid range \[1e-30, 100\] m"):
        BicycleParameters(**values)


def test_errors_are_bicycle_errors(tmp_path):
    with pytest.raises(BicycleError):
        load_model(write_model(tmp_path, {"w": -1.0}))
    assert issubclass(ParameterError, ValueError)


# ---------------------------------------------------------------------------------------------
# Validation: one test per check


def test_missing_key(tmp_path):
    path = write_model(tmp_path, remove=("IBxz",))
    assert_error(path, "IBxz", None, match="missing parameter")


def test_unknown_key(tmp_path):
    path = write_model(tmp_path, {"IBxy": 0.5})
    assert_error(path, "IBxy", "0.5", match="unknown parameter")


def test_non_numeric_value(tmp_path):
    path = write_model(tmp_path, {"c": "0.08 m"})
    assert_error(path, "c", "'0.08 m'", match="not a number")


def test_boolean_is_not_a_number(tmp_path):
    path = write_model(tmp_path, {"mR": True})
    assert_error(path, "mR", "True", match="not a number")


@pytest.mark.parametrize("value, text", [(math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf")])
def test_non_finite_value(tmp_path, value, text):
    path = write_model(tmp_path, {"zB": value})
    assert_error(path, "zB", f"zB = {text}", match="not finite")


@pytest.mark.parametrize("key", ["mR", "mB", "mH", "mF"])
def test_negative_mass(tmp_path, key):
    path = write_model(tmp_path, {key: -0.5})
    assert_error(path, key, "-0.5", match="outside its valid range [0, 1e+30] kg")


def test_zero_total_mass(tmp_path):
    path = write_model(tmp_path, {"mR": 0.0, "mB": 0.0, "mH": 0.0, "mF": 0.0})
    assert_error(path, "mB", None, match="total mass mR + mB + mH + mF is zero")


@pytest.mark.parametrize("key", ["rR", "rF", "w"])
@pytest.mark.parametrize("value", [0.0, -0.3])
def test_non_positive_length(tmp_path, key, value):
    path = write_model(tmp_path, {key: value})
    assert_error(path, key, f"{key} = {value!r} m", match="outside its valid range [1e-30, 100] m")


@pytest.mark.parametrize("g", [-9.81, 0.0])
def test_gravity_must_be_positive(tmp_path, g):
    """K0 is the stiffness per unit gravity (Appendix A): a bicycle without gravity is refused, not
    linearized into a division by zero."""
    path = write_model(tmp_path, {"g": g})
    assert_error(path, "g", repr(g), match=r"outside its valid range (0, 1e+30] m/s^2")


@pytest.mark.parametrize("lam", [math.pi / 2, -math.pi / 2, 2.0, -2.0])
def test_steer_axis_tilt_out_of_range(tmp_path, lam):
    path = write_model(tmp_path, {"lam": lam})
    assert_error(path, "lam", f"lam = {lam!r} rad", match="outside its valid range (-pi/2, pi/2) rad")


@pytest.mark.parametrize("lam", [np.nextafter(math.pi / 2, 0.0), np.nextafter(-math.pi / 2, 0.0), 0.0])
def test_steer_axis_tilt_just_inside(tmp_path, lam):
    assert load_model(write_model(tmp_path, {"lam": float(lam)})).lam == lam


def test_inertia_not_positive_semidefinite(tmp_path):
    # [[1, 0, 2], [0, 3, 0], [2, 0, 1]] has principal moments -1, 3, 3.
    path = write_model(tmp_path, {"IBxx": 1.0, "IBxz": 2.0, "IByy": 3.0, "IBzz": 1.0})
    error = assert_error(path, "IBxx", "IBxz = 2.0", match="not positive semi-definite")
    assert "rear frame B" in str(error)


def test_negative_wheel_inertia(tmp_path):
    path = write_model(tmp_path, {"IRxx": -0.06})
    assert_error(path, "IRxx", "IRxx = -0.06", match="outside its valid range [0, 1e+30] kg m^2")


def test_inertia_not_positive_semidefinite_front_frame(tmp_path):
    # IHxz^2 = 0.0036 > IHxx IHzz = 0.05892 * 0.00708 = 0.000417: a negative principal moment.
    path = write_model(tmp_path, {"IHxz": 0.06})
    error = assert_error(path, "IHxx", "IHxz = 0.06", match="not positive semi-definite")
    assert "front frame H" in str(error)


def one_warning(path: Path) -> str:
    with pytest.warns(ParameterWarning) as record:
        load_model(path)
    messages = [str(w.message) for w in record]
    assert len(messages) == 1, messages
    assert messages[0].startswith(f"{path}: "), messages[0]
    return messages[0]


def test_triangle_inequality_frame_is_a_warning(tmp_path):
    # IByy = 20 exceeds IBxx + IBzz (= 12, the sum of the other two principal moments) by 8.
    path = write_model(tmp_path, {"IByy": 20.0})
    message = one_warning(path)
    assert ("inertia of the rear frame B breaks the triangle inequality of the principal moments: IByy = 20.0 "
            "exceeds IBxx + IBzz = 12.0, by 8 kg m^2; the file gives no uncertainties") in message


def test_triangle_inequality_in_plane(tmp_path):
    # In-plane principal moments of [[9.2, 2.4], [2.4, 2.8]]: 6 +- sqrt(3.2^2 + 2.4^2) = 6 +- 4, so
    # 10 <= 2 + IByy needs IByy >= 8; IByy = 7 breaks it by 1.
    path = write_model(tmp_path, {"IByy": 7.0})
    message = one_warning(path)
    assert "the larger in-plane principal moment 10 exceeds the smaller one plus IByy, 9, by 1 kg m^2" in message


def test_triangle_inequality_wheel_is_a_warning(tmp_path):
    # A disc has IFyy <= 2 IFxx; 0.3 > 2 * 0.1405 = 0.281, by 0.019.
    message = one_warning(write_model(tmp_path, {"IFyy": 0.3}))
    assert "front wheel F breaks the triangle inequality" in message and "by 0.019 kg m^2" in message


def test_triangle_inequality_with_uncertainties(tmp_path):
    # IFyy = 0.3 +- 0.01, IFxx = 0.1405 +- 0.002: the margin 2 IFxx - IFyy = -0.019 has standard
    # deviation sqrt((2 * 0.002)^2 + 0.01^2) = 0.010770, so the violation is 1.764 of them.
    lines = [f"{k} = {v!r}" for k, v in load_model(BENCHMARK_TOML).as_dict().items() if k not in ("IFxx", "IFyy")]
    path = tmp_path / "WideBenchmark.txt"
    path.write_text("\n".join(lines + ["IFxx = 0.1405+/-0.002", "IFyy = 0.3+/-0.01"]) + "\n")
    message = one_warning(path)
    assert ("the file's uncertainties of IFxx, IFyy give this margin a standard deviation of 0.0108 kg m^2 "
            "(taken as independent), so the violation is 1.76 standard deviations, outside the uncertainties"
            ) in message
    path.write_text(path.read_text().replace("IFyy = 0.3+/-0.01", "IFyy = 0.3+/-0.03"))
    # sqrt(0.004^2 + 0.03^2) = 0.030265: 0.628 standard deviations.
    assert "0.628 standard deviations, within the uncertainties" in one_warning(path)


def test_mass_matrix_must_be_positive_definite(tmp_path):
    # Massless front frame and wheel with zero trail: M = [[ITxx, 0], [0, 0]].
    changes = {k: 0.0 for k in ("c", "mH", "mF", "IHxx", "IHxz", "IHyy", "IHzz", "IFxx", "IFyy")}
    path = write_model(tmp_path, changes)
    assert_error(path, "M", None, match="is not positive definite: it is singular to double precision")


def test_validate_without_a_file():
    values = load_model(BENCHMARK_TOML).as_dict() | {"rR": -1.0}
    with pytest.raises(ParameterError) as info:
        validate(values)
    assert str(info.value) == "parameter rR = -1.0 m is outside its valid range [1e-30, 100] m"  # no file to name


def test_validate_returns_warnings_unprefixed(benchmark_parameters):
    assert validate(benchmark_parameters.as_dict()) == []
    (message,) = validate(benchmark_parameters.as_dict() | {"mB": 1000.0})
    assert message.startswith("parameter mB = 1000.0 kg is implausible")


# ---------------------------------------------------------------------------------------------
# File-format errors


def test_file_not_found(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(ParameterError, match="model file not found") as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_unknown_extension(tmp_path):
    path = tmp_path / "bike.yaml"
    path.write_text("w: 1.02\n")
    with pytest.raises(ParameterError, match="unknown model file format '.yaml'") as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_invalid_toml(tmp_path):
    path = tmp_path / "bike.toml"
    path.write_text("[parameters]\nw = = 1\n")
    with pytest.raises(ParameterError, match="not valid TOML") as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_unknown_table(tmp_path):
    path = write_model(tmp_path)
    path.write_text(path.read_text() + "\n[extras]\nspeed = 5.0\n")
    assert_error(path, "extras", None, match="unknown key 'extras'")


def test_missing_parameters_table(tmp_path):
    path = tmp_path / "bike.toml"
    path.write_text('[meta]\nname = "x"\n')
    assert_error(path, "parameters", None, match="missing [parameters] table")


def test_meta_not_a_table(tmp_path):
    path = tmp_path / "bike.toml"
    path.write_text('meta = "x"\n[parameters]\nw = 1.02\n')
    assert_error(path, "meta", "'x'", match="[meta] must be a table")


def test_unknown_meta_key(tmp_path):
    path = write_model(tmp_path)
    path.write_text(path.read_text().replace('name = "test_bike"', 'name = "test_bike"\nauthor = "me"'))
    assert_error(path, "author", "'me'", match="unknown key meta.author")


def test_meta_value_not_a_string(tmp_path):
    path = write_model(tmp_path)
    path.write_text(path.read_text().replace('name = "test_bike"', "name = 3"))
    assert_error(path, "name", "3", match="must be a string")


def test_txt_line_without_equals(tmp_path):
    path = tmp_path / "BadBenchmark.txt"
    path.write_text("w = 1.02\nc 0.08\n")
    with pytest.raises(ParameterError, match=r"line 2: expected 'name = value', got 'c 0.08'") as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_txt_non_numeric(tmp_path):
    path = tmp_path / "BadBenchmark.txt"
    path.write_text("w = 1.02\nc = eight+/-0.1\n")
    assert_error(path, "c", "'eight+/-0.1'", match="line 2: parameter c")


def test_txt_duplicate_key(tmp_path):
    path = tmp_path / "BadBenchmark.txt"
    path.write_text("w = 1.02\nw = 1.03\n")
    assert_error(path, "w", "1.03", match="given twice")


def test_txt_validated_like_toml(tmp_path):
    lines = [f"{k} = {v!r}" for k, v in load_model(BENCHMARK_TOML).as_dict().items() if k != "rF"]
    path = tmp_path / "NoFrontWheelBenchmark.txt"
    path.write_text("\n".join(lines + ["rF = -0.35+/-0.01"]) + "\n")
    assert_error(path, "rF", "rF = -0.35 m", match="outside its valid range")
