"""The package's layers (``[tool.importlinter]`` in pyproject.toml) and the
hooks through which a lower layer's method reaches a higher one
(``python/twmr/_hooks.py``)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import twmr
from twmr._hooks import Hook

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(package_parent: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    # The contracts of pyproject.toml, on the copy of python/twmr under
    # `package_parent` (first on the path, so grimp reads that copy), and the
    # studies of the repository root.
    return subprocess.run(
        [str(LINT), "--no-cache", "--no-logo", str(ROOT / "pyproject.toml")],
        cwd=cwd,
        env={"PYTHONPATH": f"{package_parent}:{ROOT}", "PATH": str(LINT.parent)},
        capture_output=True,
        text=True,
        timeout=120,
    )


def _copy(tmp_path: Path) -> Path:
    src = ROOT / "python" / "twmr"
    dst = tmp_path / "twmr"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    return dst


def test_the_package_keeps_its_layers(tmp_path):
    # Every module's imports, function-local ones included, point down the
    # layer list: lint-imports exits 0 and says the contract is kept.
    out = _lint(ROOT / "python", tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "2 kept, 0 broken" in out.stdout


@pytest.mark.parametrize(
    ("module", "old", "new", "edge"),
    [
        # The back-edges of the former import cycle, reintroduced as the lazy
        # imports they were: each must break the contract, or it checks nothing.
        (
            "scenario.py",
            "        return to_toml_hook(self, controller=controller, options=options)",
            "        from twmr import config\n\n"
            "        return config.dumps(self, controller=controller, options=options)",
            "twmr.scenario is not allowed to import twmr.config",
        ),
        (
            "result.py",
            "        return plot_hook(self, signals, ax=ax, **kwargs)",
            "        from twmr import plotting\n\n"
            "        return plotting.plot(self, signals, ax=ax, **kwargs)",
            "twmr.result is not allowed to import twmr.plotting",
        ),
        # The library reaching up into the studies that regenerate the docs.
        (
            "reproduce.py",
            "def write(\n",
            "def write_doc() -> None:\n    from studies import reproduction  # noqa: F401\n\n\n"
            "def write(\n",
            "twmr is not allowed to import studies",
        ),
    ],
)
def test_a_back_edge_breaks_the_contract(tmp_path, module, old, new, edge):
    pkg = _copy(tmp_path / "src")
    f = pkg / module
    text = f.read_text(encoding="utf-8")
    assert text.count(old) == 1
    f.write_text(text.replace(old, new), encoding="utf-8")
    out = _lint(tmp_path / "src", tmp_path)
    assert out.returncode != 0
    assert edge in out.stdout, out.stdout


def test_every_hook_is_implemented_whichever_module_comes_first():
    # Python runs twmr/__init__.py (which imports every implementing module)
    # before any twmr.<module>, so importing the lowest module first still
    # leaves no hook unimplemented.
    code = (
        "from twmr.result import SimResult\n"
        "from twmr._hooks import Hook\n"
        "missing = [h.name for h in Hook.every if not h.implemented]\n"
        "assert not missing, missing\n"
        "assert len(Hook.every) >= 9, len(Hook.every)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert all(h.implemented for h in Hook.every)


def test_an_unimplemented_hook_says_where_its_work_lives():
    h: Hook[[int], int] = Hook("Thing.method", "twmr.somewhere")
    try:
        with pytest.raises(RuntimeError, match=r"Thing.method is implemented in twmr.somewhere"):
            h(1)
        h.implement(lambda x: 2 * x)
        assert h(3) == 6
    finally:
        Hook.every.remove(h)


def test_the_methods_reach_their_hooks(tmp_path):
    # The methods of the lower layer do the higher layer's work: a save and
    # load round trip, a CSV of the columns, and the scenario file of a
    # scenario reading back equal.
    sc = twmr.Scenario(command=twmr.Step(start=0.1, distance=0.1), duration=0.3)
    r = twmr.simulate(sc)
    assert twmr.SimResult.load(r.save(tmp_path / "r.npz")) == r
    header = r.to_csv(tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.split(",") == [name for name, _ in twmr.result.COLUMNS]
    assert twmr.config.loads(sc.to_toml()).scenario == sc
