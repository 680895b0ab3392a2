"""cli.py fit and membrane.applications.fitting: known parameters recovered from synthetic
data with seeded noise, for each law and data type; warnings where a bound
is active or a parameter undetermined; bad data refused in one line.

Tolerances: with 0.5 % multiplicative noise on 40 points per data set, a
parameter's standard error is of order 0.5 % / sqrt(40) times its
sensitivity factor; the bounds below (1 to 5 %) are several standard errors,
and each test also checks the reported stderr covers the error found.
"""
import json

import numpy as np
import pandas as pd
import pytest

from membrane import Gent, Membrane, MooneyRivlin, NeoHookean, NoEquilibriumError, Ogden, Yeoh
from membrane.errors import InvalidInputError
from membrane.applications.fitting import check_data, fit, nominal_stress
from membrane.materials import read_material_file

from cli_helpers import run_cli, error_lines

STRETCH = np.linspace(1.02, 3.5, 40)
NOISE = 0.005


def _synthetic(material, kinds, seed=3, stretch=STRETCH):
    rng = np.random.default_rng(seed)
    out = []
    for kind in kinds:
        stress = nominal_stress(material, kind, stretch)
        out.append((kind, {"stretch": stretch.copy(),
                           "stress_pa": stress * (1 + NOISE * rng.standard_normal(stretch.size))}))
    return out


CASES = [  # (law, true material, its parameters, terms, relative tolerance)
    ("mooney-rivlin", MooneyRivlin(8045.0, 5015.0), {"c1": 8045.0, "c2": 5015.0}, 2, 0.02),
    ("neo-hookean", NeoHookean(8000.0), {"c1": 8000.0}, 2, 0.01),
    ("gent", Gent(16e3, 40.0), {"mu": 16e3, "jm": 40.0}, 2, 0.02),
    ("yeoh", Yeoh(4e3, -100.0, 10.0), {"c1": 4e3, "c2": -100.0, "c3": 10.0}, 2, 0.05),
    ("ogden", Ogden((12e3,), (3.0,)), {"mu1": 12e3, "alpha1": 3.0}, 1, 0.02),
    ("ogden", Ogden((16090.0, -10030.0), (2.0, -2.0)),
     {"mu1": 16090.0, "alpha1": 2.0, "mu2": -10030.0, "alpha2": -2.0}, 2, 0.05),
]


@pytest.mark.nojit
@pytest.mark.parametrize("law, material, truth, terms, tol", CASES,
                         ids=[f"{c[0]}-{c[3]}" for c in CASES])
@pytest.mark.parametrize("kinds", [("uniaxial",), ("equibiaxial",), ("planar",),
                                   ("uniaxial", "equibiaxial", "planar")],
                         ids=["uniaxial", "equibiaxial", "planar", "all"])
def test_fit_recovers_known_parameters(law, material, truth, terms, tol, kinds):
    result = fit(law, _synthetic(material, kinds), terms=terms)
    # one data type cannot always separate every parameter of a law (the
    # package warns then); with all three, everything must be determined
    determined = [w for w in result.warnings if "not determined" in w]
    if len(kinds) == 3:
        assert not determined, result.warnings
    for key, value in truth.items():
        if any(w.startswith(key + " ") for w in determined):
            continue
        got = result.parameters[key]
        # the reported standard error must cover the error made; the fixed
        # tolerance holds where the data determine the law well (all three
        # tests, or a law of at most three constants: one test type leaves
        # a two-term Ogden's four constants correlated, ~10 % apart)
        assert abs(got - value) <= 6.0 * result.stderr[key] + 1e-9 * abs(value), (key, result)
        if len(kinds) == 3 or len(truth) <= 3:
            assert got == pytest.approx(value, rel=tol, abs=1e-9), (key, result)
    assert result.r2 > 0.999
    assert result.n_points == 40 * len(kinds)


def test_mooney_rivlin_negative_c2_is_a_warning_not_a_silent_clamp():
    """Data of a silicone that stiffens at large stretch (Yeoh with a strong
    c3) want a large C1 and a negative C2: the fit sits at c2 = 0 and says so."""
    data = _synthetic(Yeoh(5e3, -200.0, 50.0), ("uniaxial",))
    result = fit("mooney-rivlin", data)
    assert result.parameters["c2"] == pytest.approx(0.0, abs=1e-6)
    assert any("c2" in w and "bound" in w and "negative" in w for w in result.warnings)


def test_undetermined_parameter_is_a_warning():
    """Gent data that never approach the locking cannot pin jm down."""
    data = _synthetic(Gent(16e3, 500.0), ("uniaxial",), stretch=np.linspace(1.01, 1.3, 30))
    result = fit("gent", data)
    assert any(w.startswith("jm ") and "not determined" in w for w in result.warnings)


def test_weighting_changes_what_counts():
    """Relative weighting fits the small-strain modulus better than absolute
    weighting when the law cannot match the whole range."""
    data = _synthetic(Yeoh(5e3, -200.0, 50.0), ("uniaxial",))
    small = data[0][1]["stretch"] < 1.1
    errors = {}
    for weighting in ("relative", "absolute"):
        r = fit("neo-hookean", data, weighting=weighting)
        pred = nominal_stress(r.material, "uniaxial", data[0][1]["stretch"][small])
        errors[weighting] = np.max(np.abs(pred / data[0][1]["stress_pa"][small] - 1))
    assert errors["relative"] < 0.5 * errors["absolute"]


def test_max_stretch_limits_the_range():
    data = _synthetic(MooneyRivlin(8045.0, 5015.0), ("uniaxial",))
    result = fit("mooney-rivlin", data, max_stretch=2.0)
    assert result.n_points == int(np.sum(STRETCH <= 2.0))


def _inflation_data(material, seed=5, noise=0.002):
    m = Membrane(material=material)
    rng = np.random.default_rng(seed)
    rows = []
    for force in (0.0, 0.981, 1.962):
        for p in np.linspace(3e3, 14e3, 40):
            eq = m.solve(p, force)
            if eq.lifted:
                rows.append((p * (1 + noise * rng.standard_normal()), force, eq.height))
    cols = list(zip(*rows))
    return {"pressure_pa": np.array(cols[0]), "force_n": np.array(cols[1]),
            "height_m": np.array(cols[2])}


def test_inflation_fit_recovers_mooney_rivlin():
    """h0-p data made by the solver (0.2 % noise on the pressure) give back
    the paper's constants: the solver is the forward model."""
    result = fit("mooney-rivlin", [("inflation", _inflation_data(MooneyRivlin()))])
    assert result.parameters["c1"] == pytest.approx(8045.0, rel=0.01)
    assert result.parameters["c2"] == pytest.approx(5015.0, rel=0.02)
    assert not result.warnings
    assert result.rms_pa < 0.005 * 14e3


@pytest.mark.parametrize("frame, words", [
    (pd.DataFrame({"stretch": [1.1, 1.2]}), "missing column"),
    (pd.DataFrame({"stretch": [1.1, -1.0], "stress_pa": [1.0, 2.0]}), "stretch = -1.0"),
    (pd.DataFrame({"stretch": [1.1, float("nan")], "stress_pa": [1.0, 2.0]}), "not a finite"),
    (pd.DataFrame({"stretch": [1.1, "x"], "stress_pa": [1.0, 2.0]}), "'x'"),
])
def test_bad_data_names_the_value(frame, words):
    with pytest.raises(InvalidInputError, match=words):
        check_data("uniaxial", frame, "test.csv")


def test_bad_inflation_data():
    frame = pd.DataFrame({"pressure_pa": [-5.0], "force_n": [0.0], "height_m": [0.01]})
    with pytest.raises(InvalidInputError, match="pressure_pa = -5.0"):
        check_data("inflation", frame, "x.csv")


def test_too_few_points():
    data = [("uniaxial", {"stretch": np.array([1.1, 1.2]), "stress_pa": np.array([1.0, 2.0])})]
    with pytest.raises(InvalidInputError, match="need at least 4"):
        fit("yeoh", data)


# --------------------------------------------------------------- command line
def _run(*args):
    return run_cli(*args, timeout=600)


@pytest.mark.nojit
def test_the_covariance_is_what_refits_scatter_by():
    """fit's covariance (the parameters' order): symmetric, positive
    semi-definite, its diagonal the squared standard errors; and, checked
    against something it does not compute, the scatter of 300 refits of
    fresh noise (0.5 % relative, as the fit weights it) around the truth.
    The reported covariance, averaged over the refits (one fit's s^2 over 38
    degrees of freedom scatters by sqrt(2/38) = 23 %), against their
    empirical covariance: each variance within 20 % (a variance from 300
    draws scatters by sqrt(2/300) = 8 %), the correlation within 0.1."""
    truth = Gent(16e3, 40.0)
    result = fit("gent", _synthetic(truth, ("uniaxial",), seed=11))
    cov = np.array(result.covariance)
    keys = list(result.parameters)
    assert cov.shape == (2, 2) and np.array_equal(cov, cov.T)
    assert np.linalg.eigvalsh(cov).min() >= -1e-12 * np.abs(cov).max()
    assert np.sqrt(np.diag(cov)) == pytest.approx([result.stderr[k] for k in keys], rel=1e-12)
    fits = [fit("gent", _synthetic(truth, ("uniaxial",), seed=100 + k)) for k in range(300)]
    draws = np.array([[f.parameters[key] for key in keys] for f in fits])
    empirical = np.cov(draws.T)
    reported = np.mean([f.covariance for f in fits], axis=0)
    assert np.diag(reported) == pytest.approx(np.diag(empirical), rel=0.2), (reported, empirical)
    corr = reported[0, 1] / np.sqrt(reported[0, 0] * reported[1, 1])
    corr_mc = empirical[0, 1] / np.sqrt(empirical[0, 0] * empirical[1, 1])
    assert corr == pytest.approx(corr_mc, abs=0.1), (corr, corr_mc)


def test_cli_fit_json_out_and_material_file(tmp_path):
    """fit --json keys (contract), --out writes a material file that
    --material-file reads, and solve --json names the material used."""
    data = _synthetic(Gent(16e3, 40.0), ("uniaxial",))[0][1]
    csv = tmp_path / "uni.csv"
    pd.DataFrame(data).to_csv(csv, index=False)
    toml = tmp_path / "gent.toml"
    png = tmp_path / "fit.png"
    r = _run("fit", "--law", "gent", "--uniaxial", str(csv), "--json", "--out", str(toml),
             "--plot", str(png))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"law", "parameters", "stderr", "covariance", "r2", "rms_pa",
                        "n_points", "n_fitted", "warnings"}
    assert out["law"] == "gent" and set(out["parameters"]) == {"mu", "jm"}
    assert out["parameters"]["jm"] == pytest.approx(40.0, rel=0.02)
    assert png.stat().st_size > 10_000
    material = read_material_file(toml)
    assert material == Gent(out["parameters"]["mu"], out["parameters"]["jm"])
    r = _run("solve", "--material-file", str(toml), "--pressure-kpa", "5", "--force-n", "0.5",
             "--json")
    assert r.returncode == 0, r.stderr
    solved = json.loads(r.stdout)
    assert solved["material"] == material.spec()
    direct = Membrane(material=material).solve(5e3, 0.5)
    assert solved["height_mm"] == pytest.approx(direct.height * 1e3, rel=1e-12)


@pytest.mark.parametrize("args, words", [
    (["--law", "gent"], "at least one data set"),
    (["--law", "gent", "--uniaxial", "/nonexistent.csv"], "no such file"),
    (["--law", "rubber", "--uniaxial", "x.csv"], "invalid choice"),
    (["--law", "ogden", "--terms", "4", "--uniaxial", "x.csv"], "--terms 4"),
    (["--law", "gent", "--uniaxial", "x.csv", "--max-stretch", "0.5"], "--max-stretch 0.5"),
])
def test_cli_fit_bad_input_is_one_line(args, words):
    r = _run("fit", *args)
    assert r.returncode == 2
    assert words in r.stderr and len(error_lines(r.stderr)) == 1, r.stderr


def test_real_ecoflex_0030_data():
    """The shipped extract of a real tensile test (examples/, credited there):
    a Gent fit near the jm the literature reports for Ecoflex 00-30 (about
    40), a better fit than Mooney-Rivlin, which wants a negative C2 and says so."""
    from cli_helpers import ROOT
    from membrane.applications.fitting import read_data
    import os
    data = [("uniaxial", read_data("uniaxial", os.path.join(ROOT, "examples",
                                                            "ecoflex0030_uniaxial.csv")))]
    gent = fit("gent", data)
    assert 30.0 < gent.parameters["jm"] < 70.0
    assert gent.stderr["jm"] < 0.2 * gent.parameters["jm"]
    mr = fit("mooney-rivlin", data)
    assert any("negative c2" in w for w in mr.warnings)
    assert gent.r2 > 0.97 > mr.r2 + 0.1
    ogden = fit("ogden", data, terms=2)
    assert any("fewer Ogden terms" in w for w in ogden.warnings)


def test_shipped_material_file_is_the_fit_of_the_shipped_data():
    """examples/ecoflex0030_gent.toml (the README's example) is what
    `cli.py fit --law gent` makes of examples/ecoflex0030_uniaxial.csv."""
    from cli_helpers import ROOT
    from membrane.applications.fitting import read_data
    import os
    data = [("uniaxial", read_data("uniaxial", os.path.join(ROOT, "examples",
                                                            "ecoflex0030_uniaxial.csv")))]
    shipped = read_material_file(os.path.join(ROOT, "examples", "ecoflex0030_gent.toml"))
    fresh = fit("gent", data)
    # within 1e-5 of each parameter's standard error: the data determine jm
    # only to +-6, so the cost is flat along it and the optimiser's last
    # digits (xtol 1e-12) move with the numpy and scipy builds (1.5e-7 of a
    # standard error between two of them), while any real change to the fit
    # moves the answer by a good part of one
    for key in ("mu", "jm"):
        assert abs(getattr(shipped, key) - fresh.parameters[key]) <= 1e-5 * fresh.stderr[key]


INFLATION_LAWS = [
    ("neo-hookean", NeoHookean(8045.0), {"c1": 8045.0}, 2),
    ("gent", Gent(16e3, 40.0), {"mu": 16e3, "jm": 40.0}, 2),
    ("yeoh", Yeoh(8e3, 400.0, 20.0), {"c1": 8e3, "c2": 400.0, "c3": 20.0}, 2),
    ("ogden", Ogden((12e3,), (3.0,)), {"mu1": 12e3, "alpha1": 3.0}, 1),
]


@pytest.mark.slow
@pytest.mark.parametrize("law, material, truth, terms", INFLATION_LAWS,
                         ids=[c[0] for c in INFLATION_LAWS])
def test_inflation_fit_recovers_each_law(law, material, truth, terms):
    """Inflation data (h0 against p under 0, 1 and 2 N, made by the solver,
    0.2 % noise on the pressure) give back each law's constants within a few
    of the reported standard errors."""
    m = Membrane(material=material)
    rng = np.random.default_rng(21)
    rows = []
    for force in (0.0, 0.981, 1.962):
        for h in np.linspace(0.002, 0.02, 12):
            try:
                eq = m.pressure_for(h, force)
            except NoEquilibriumError:  # a height this load cannot reach: no data point
                continue
            rows.append((eq.pressure * (1 + 0.002 * rng.standard_normal()), force, h))
    cols = list(zip(*rows))
    data = {"pressure_pa": np.array(cols[0]), "force_n": np.array(cols[1]),
            "height_m": np.array(cols[2])}
    result = fit(law, [("inflation", data)], terms=terms)
    for key, value in truth.items():
        got = result.parameters[key]
        assert abs(got - value) <= 6.0 * result.stderr[key] + 1e-6 * abs(value), (key, result)
        assert got == pytest.approx(value, rel=0.1), (key, result)
    assert result.rms_pa < 0.01 * data["pressure_pa"].max()
