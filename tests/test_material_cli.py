"""The material contract at the command line and in scenes (issue 11):
--material SPEC with the laws and keys exactly as documented, --material-file,
solve --json's "material" key, and one line with exit 2 for every mistake."""
import json

import pytest

from cli_helpers import run_cli, error_lines
from controller.replay.scene import SceneError, parse_scene, scene_membrane
from membrane import GRAVITY, Gent, Membrane, MooneyRivlin, NeoHookean, Ogden, Yeoh
from membrane.materials import parse_material

SPECS = [
    ("mooney-rivlin:c1=8045,c2=5015", MooneyRivlin(8045.0, 5015.0)),
    ("neo-hookean:c1=8045", NeoHookean(8045.0)),
    ("gent:mu=16000,jm=40", Gent(16000.0, 40.0)),
    ("yeoh:c1=4000,c2=-100,c3=10", Yeoh(4000.0, -100.0, 10.0)),
    ("ogden:mu1=12000,alpha1=3", Ogden((12000.0,), (3.0,))),
    ("ogden:mu1=16090,alpha1=2,mu2=-10030,alpha2=-2", Ogden((16090.0, -10030.0), (2.0, -2.0))),
    ("ogden:mu1=10000,alpha1=1.5,mu2=50,alpha2=5,mu3=-100,alpha3=-2",
     Ogden((10e3, 50.0, -100.0), (1.5, 5.0, -2.0))),
]


@pytest.mark.parametrize("spec, material", SPECS, ids=[s for s, _ in SPECS])
def test_specs_parse_to_their_laws(spec, material):
    assert parse_material(spec) == material
    assert parse_material(material.spec()) == material


def test_solve_json_names_the_material_and_matches_python():
    r = run_cli("solve", "--material", "gent:mu=16000,jm=40", "--pressure-kpa", "5",
                "--force-n", "1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["material"] == "gent:mu=16000,jm=40"
    eq = Membrane(material=Gent(16e3, 40.0)).solve(5e3, 1.0)
    assert out["height_mm"] == pytest.approx(eq.height * 1e3, rel=1e-12)
    r = run_cli("solve", "--pressure-kpa", "5", "--force-n", "1", "--json")
    assert json.loads(r.stdout)["material"] == "mooney-rivlin:c1=8045,c2=5015"


def test_every_membrane_command_takes_a_material(tmp_path):
    spec = "yeoh:c1=8000,c2=400,c3=20"
    r = run_cli("stack", "--masses-g", "100,120", "--pressure-kpa", "10", "--material", spec,
                "--json")
    assert r.returncode == 0, r.stderr
    heights = json.loads(r.stdout)["heights_mm"]
    m = Membrane(material=parse_material(spec))
    assert heights[0] == pytest.approx(m.solve(10e3, 0.1 * GRAVITY).height * 1e3, rel=1e-9)
    out = tmp_path / "t.parquet"
    r = run_cli("table", "--material", spec, "--h-count", "11", "--f-count", "5", "--out", out)
    assert r.returncode == 0, r.stderr
    r = run_cli("table-info", out, "--json")
    meta = json.loads(r.stdout)
    assert meta["membrane"]["law"] == "yeoh" and meta["membrane"]["c3_pa"] == 20.0


@pytest.mark.parametrize("args, words", [
    (["--material", "rubber:mu=1"], "unknown law 'rubber'"),
    (["--material", "gent:mu=16000"], "missing jm"),
    (["--material", "gent:mu=16000,jm=40,c1=3"], "unknown parameter"),
    (["--material", "gent:mu=16000,jm=-1"], "jm = -1"),
    (["--material", "gent:mu=-5,jm=40"], "mu = -5"),
    (["--material", "yeoh:c1=0,c2=0,c3=0"], "c1 = 0"),
    (["--material", "ogden:mu1=1000,alpha1=-2"], "mu alpha > 0"),
    (["--material", "ogden:mu1=1000"], "missing alpha1"),
    (["--material", "mooney-rivlin:c1=8045"], "missing c2"),
    (["--material", "mooney-rivlin:c1=abc,c2=1"], "not key=number"),
    (["--material", "gent:mu=16000,jm=40", "--c1", "3"], "not --material and --c1"),
    (["--material-file", "/nonexistent.toml"], "material file"),
])
def test_material_mistakes_are_one_line_exit_2(args, words):
    r = run_cli("solve", "--pressure-kpa", "5", "--force-n", "1", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr


@pytest.mark.parametrize("text, words", [
    ('[material]\nlaw = "gent"\nmu = 16000.0\n', "missing jm"),
    ('[material]\nmu = 16000.0\n', "law"),
    ('[material]\nlaw = "gent"\nmu = "soft"\njm = 40\n', "not a number"),
    ('law = "gent"\n', "no [material] table"),
    ('[material\n', "not TOML"),
])
def test_material_file_mistakes(tmp_path, text, words):
    path = tmp_path / "m.toml"
    path.write_text(text)
    r = run_cli("solve", "--pressure-kpa", "5", "--material-file", path, "--force-n", "1")
    assert r.returncode == 2
    assert words in r.stderr and len(error_lines(r.stderr)) == 1, r.stderr


def test_material_file_round_trip(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('# Ecoflex 00-30, say\n[material]\nlaw = "ogden"\nmu1 = 12000\nalpha1 = 3.0\n')
    r = run_cli("solve", "--pressure-kpa", "5", "--force-n", "1", "--material-file", path,
                "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["material"] == Ogden((12e3,), (3.0,)).spec()


SCENE = """
[run]
name = "s"
[targets]
force_n = [1.0]
[membrane]
material = "{spec}"
"""


def test_scene_material_and_its_errors():
    scene = parse_scene(SCENE.format(spec="gent:mu=16000,jm=40"))
    assert scene_membrane(scene).material == Gent(16e3, 40.0)
    for spec, words in (("gent:mu=16000", "missing jm"), ("rubber:x=1", "unknown law")):
        with pytest.raises(SceneError, match=words):
            parse_scene(SCENE.format(spec=spec))
