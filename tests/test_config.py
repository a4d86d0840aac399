"""Case files: units at load, overrides, and every class of bad input through the CLI
(exit code, one-line message naming the key, nothing written)."""

import os
import subprocess
import sys

import pytest

from taichi_lube import ConfigError, load_config
from taichi_lube.cli import _setting
from taichi_lube.config import default_case_path

from test_reliability import cli

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}


def test_default_case_loads_in_si_with_units():
    case = load_config()
    assert case.engine.bore == pytest.approx(0.120)
    assert case.engine.crank_radius == pytest.approx(0.0625)
    assert case.skirt.clearance == pytest.approx(35e-6)
    assert case.lubricant.viscosity == pytest.approx(6.45993e-3, rel=1e-12)    # "6.45993 mPa s"
    assert case.skirt.profile == pytest.approx((0.0, 0.0, 66.8857e-6), rel=1e-12)
    assert case.operating.rpm == 1000
    assert case.skirt.relief_start == 60.0


def test_overrides_with_units_and_bare_numbers():
    case = load_config(**{"skirt.clearance": "30 um", "operating.rpm": 1500}, numerics__crank_step=2)
    assert case.skirt.clearance == pytest.approx(30e-6)
    assert case.operating.rpm == 1500 and case.numerics.crank_step == 2
    assert load_config(**{"engine.bore": 0.1}).engine.bore == 0.1    # bare number: metres
    assert load_config(**{"skirt.relief_end": "2 rad"}).skirt.relief_end == pytest.approx(114.59, rel=1e-4)


def write_case(tmp_path, edit=None, drop=None, extra=""):
    text = open(default_case_path()).read()
    for old, new in (edit or {}).items():
        assert old in text
        text = text.replace(old, new)
    if drop:
        text = "\n".join(line for line in text.splitlines() if not line.startswith(drop))
    p = tmp_path / "case.toml"
    p.write_text(text + extra)
    return p


CASES = [
    (dict(edit={"viscosity = ": "viscosty = "}), "unknown key lubricant.viscosty (did you mean 'viscosity'?)"),
    (dict(extra="\n[opertaing]\nrpm = 3\n"), "unknown section [opertaing] (did you mean 'operating'?)"),
    (dict(drop="bore ="), "missing required key engine.bore"),
    (dict(edit={'clearance = "35 um"': 'clearance = "35 kg"'}), "skirt.clearance='35 kg': 'kg' is a mass unit, expected a length unit"),
    (dict(edit={'clearance = "35 um"': 'clearance = "35 furlong"'}), "skirt.clearance='35 furlong': unknown unit 'furlong'"),
    (dict(edit={'clearance = "35 um"': 'clearance = "-5 um"'}), "skirt.clearance='-5 um': expected a value > 0"),
    (dict(edit={'a = "30 mm"': 'a = "80 mm"'}), "piston.a='80 mm': the pin axis must lie on the skirt, 0 < a < skirt.length=70 mm"),
    (dict(edit={'"0 um", "66.8857 um"]': '"0 um", "-500 um"]'}), "skirt.profile=['0 um', '0 um', '-500 um']: closes the gap"),
    (dict(edit={'cavitation = "jfo"': 'cavitation = "elrod"'}), "numerics.cavitation='elrod': expected one of jfo, reynolds, half-sommerfeld, none"),
    (dict(edit={'crank_step = "1 deg"': 'crank_step = "7 deg"'}), "numerics.crank_step='7 deg': expected a step in [0.01, 10] deg that divides 720"),
    (dict(edit={'skirt = "builtin"': 'skirt = "rigid"'}), "compliance.skirt='rigid': expected 'builtin' or a matrix path"),
    (dict(edit={'liner = "builtin"': 'liner = "fe/none.mtx"'}), "compliance.liner='fe/none.mtx': no such file"),
    (dict(edit={'skirt_thickness = "6 mm"': 'skirt_thickness = "0 mm"'}), "compliance.skirt_thickness='0 mm': expected a value > 0"),
    (dict(edit={"elastic_tol = 1e-6": "elastic_tol = 2.0"}), "numerics.elastic_tol=2.0: expected a number in (0, 1)"),
    (dict(edit={"rpm = 1000": 'rpm = "fast"'}), "operating.rpm='fast': expected '<number> <unit>'"),
    (dict(edit={"periodic_tol = 0.001": "contact_threshold = 1.5\nperiodic_tol = 0.001"}),
     "numerics.contact_threshold=1.5: expected a fraction in [0, 1)"),
]


@pytest.mark.parametrize("spec, message", CASES)
def test_bad_case_files_through_the_cli(capsys, tmp_path, spec, message):
    case = write_case(tmp_path, **spec)
    out = tmp_path / "out"
    for cmd in (["check", str(case)], ["run", str(case), "--out", str(out), "--quiet"]):
        capsys.readouterr()
        rc, _, err = cli(capsys, *cmd)
        assert rc == 2
        assert message in err, err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()                       # nothing written from a failed validation


@pytest.mark.parametrize("spec, message", [CASES[0], CASES[-1]])
def test_bad_case_files_through_the_console_script(tmp_path, spec, message):
    """The same refusals from a process of its own, as a shell sees them: the exit status of
    the process, one line on stderr, no traceback."""
    case = write_case(tmp_path, **spec)
    out = tmp_path / "out"
    for cmd in (["check", str(case)], ["run", str(case), "--out", str(out), "--quiet"]):
        r = subprocess.run([sys.executable, "-m", "taichi_lube.cli", *cmd], capture_output=True, text=True,
                           env=ENV, timeout=120)
        assert r.returncode == 2
        assert message in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("body, message", [
    ("crank_deg,pressure_bar\n0,1\n5,nan\n", "NaN or infinite value in row 3"),
    ("crank_deg,pressure_bar\n" + "".join(f"{d},1\n" for d in range(0, 720, 5)).replace("30,1\n25,1\n", ""),
     None),
    ("crank_deg,pressure_bar\n0,1\n10,1\n5,1\n", "crank angles must increase"),
    ("crank_deg,pressure_bar\n0,1\n100,2\n200,1\n", "gap of 100 deg after 0 deg"),
    ("crank_deg,pressure\n0,1\n5,1\n", "names no unit"),
])
def test_pressure_csv_errors(tmp_path, body, message):
    csvp = tmp_path / "p.csv"
    csvp.write_text(body)
    if message is None:  # a complete, valid trace loads and is used
        case = load_config(**{"operating.gas_pressure": str(csvp)})
        assert case.gas_table[1].max() == pytest.approx(1e5)
        return
    with pytest.raises(ConfigError, match=message):
        load_config(**{"operating.gas_pressure": str(csvp)})


def test_cli_set_and_rpm_reach_the_case(tmp_path):
    code = ("from taichi_lube.cli import _parser, _overrides\n"
            "a = _parser().parse_args(['run', '--rpm', '1500', '--amplitude', '12um', '--set', 'skirt.clearance=30um',"
            " '--set', 'numerics.crank_step=2'])\n"
            "from taichi_lube import load_config\nc = load_config(**_overrides(a))\n"
            "print(c.operating.rpm, c.surface.waviness_amplitude, c.skirt.clearance, c.numerics.crank_step)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=60)
    assert [float(v) for v in r.stdout.split()] == pytest.approx([1500.0, 12e-6, 30e-6, 2.0], rel=1e-12), r.stderr


@pytest.mark.parametrize("setting, words", [
    ('combustion.premixed_duration="-12 deg"', "burn duration"),
    ('combustion.premixed_duration="0 deg"', "burn duration"),
    ("combustion.premixed_shape=-5", "m > -1"),
    ("combustion.wiebe_a=-6.9", "a > 0"),
    ("engine.compression_ratio=1e9", "(1, 50]"),
    ('thermal.skirt_temperature="-400 degC"', "absolute zero"),
    ('thermal.skirt_temperature="-3 K"', "absolute zero"),
    ("skirt.profile_center=5", "[0, 1]"),
    ("skirt.profile_center=-3", "[0, 1]"),
    ('piston.b="5 m"', "off the piston"),
    ('piston.pin_offset="-500 mm"', "off the piston"),
])
def test_impossible_values_are_refused_by_check_as_by_run(setting, words):
    """Values outside what the model means (issue 41, 12 and 13): each refused at load, with its
    key, so that ``check`` and ``run`` refuse alike."""
    from taichi_lube.cli import main

    key = setting.split("=")[0]
    with pytest.raises(ConfigError) as e:
        load_config(None, **dict([_setting(setting)]))
    assert key in str(e.value) and words in str(e.value), str(e.value)
    assert main(["check", "--set", setting]) == 2


@pytest.mark.parametrize("value, bare", [(5, True), ("5 Pa s", False), ("0.1 mPa s", False)])
def test_a_viscosity_outside_an_engine_oils_range_warns(value, bare):
    """A viscosity no engine oil has warns, and where it was written as a bare number (Pa s)
    the warning says to write the unit: "5" meant as 5 mPa s is a thousandfold slip."""
    from taichi_lube.config import CaseWarning

    with pytest.warns(CaseWarning, match="lubricant.viscosity") as got:
        load_config(**{"lubricant.viscosity": value})
    assert ("write the unit" in str(got[0].message)) == bare


def test_a_usual_viscosity_does_not_warn(recwarn):
    load_config(**{"lubricant.viscosity": "12 mPa s"})
    from taichi_lube.config import CaseWarning

    assert not [w for w in recwarn if issubclass(w.category, CaseWarning)]
