"""A non-editable install, run from another directory, finds its shaders and demos and renders."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (whl,) = out.glob("shadelab-*.whl")
    return whl


def test_wheel_ships_shaders_demos_and_py_typed(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("shadelab/shaders/basic_effect.vert", "shadelab/shaders/basic_effect.frag",
              "shadelab/shaders/chunks/lighting.glsl", "shadelab/shaders/chunks/fog.glsl",
              "shadelab/shaders/chunks/structures.glsl", "shadelab/_demos/colorcube.py", "shadelab/py.typed",
              "shadelab/_demos/assets.py", "shadelab/_demos/_assets/toys.gltf", "shadelab/_demos/_assets/toys.bin",
              "shadelab/_demos/_assets/checker.png", "shadelab/_demos/_assets/pair.obj",
              "shadelab/_demos/_assets/pair.mtl", "shadelab/_demos/_assets/bricks.png",
              "shadelab/_demos/_assets/part.stl"):
        assert f in names, f
    entry = [n for n in names if n.endswith("entry_points.txt")]
    text = zipfile.ZipFile(wheel).read(entry[0]).decode()
    assert "shadelab = shadelab.cli:main" in text


def test_installed_wheel_renders_from_another_directory(wheel, tmp_path):
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = (
        "import shadelab, sys; from pathlib import Path\n"
        f"assert Path(shadelab.__file__).is_relative_to({str(site)!r}), shadelab.__file__\n"
        "from shadelab.cli import main\n"
        "assert main(['render', 'assets', '-o', 'assets.png', '--size', '32x32']) == 0\n"   # its files shipped
        "sys.exit(main(['render', 'shading', '-o', 'out.png', '--size', '32x32']))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    r = subprocess.run([sys.executable, "-c", code], cwd=work, capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr + r.stdout
    assert (work / "out.png").stat().st_size > 200
