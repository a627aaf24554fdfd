"""The house: every ``python -m studies`` command answers --help, the public names import, the
old flat module names are the same modules, and the rooms keep their rules (benches import no
other bench's private names and reach no engine private but the one marked; no module
docstring longer than 40 lines; every observer has the one base)."""
import ast
import contextlib
import io
from pathlib import Path

import pytest

import studies
from studies.__main__ import BENCHES, COMMANDS, main

ROOT = Path(studies.__file__).resolve().parent


@pytest.mark.parametrize("argv", [[c, "--help"] for c in COMMANDS if c != "peer"]
                         + [["peer", "liggghts", "--help"]]
                         + [["bench", b, "--help"] for b in BENCHES] + [["--help"]])
def test_every_command_answers_help(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:          # argparse's --help
            rc = exc.code
    assert rc == 0 and "usage" in out.getvalue().lower()


def test_public_names_import():
    for name in studies.__all__:
        assert getattr(studies, name) is not None, name


def test_old_module_names_are_the_moved_modules():
    import importlib
    for old, new in studies._MOVED.items():
        assert importlib.import_module(f"studies.{old}") is importlib.import_module(f"studies.{new}")


def modules():
    for path in sorted(ROOT.rglob("*.py")):
        yield path, ast.parse(path.read_text())


def imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield (node.module or ""), [a.name for a in node.names], node.level
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], 0


def test_benches_use_public_engine_api_and_no_other_bench():
    private = []
    for path, tree in modules():
        if path.parent.name != "bench":
            continue
        for mod, names, level in imports(tree):
            parts = mod.split(".")
            if parts[0] in ("softdem", "ed_bed", "kinetic") and level == 0 and \
                    (any(p.startswith("_") for p in parts) or any(n.startswith("_") for n in names)):
                private.append(f"{path.name}: {mod} {names}")
            if level == 1 and mod in ("softdem", "ed_bed", "kinetic"):
                private.append(f"{path.name}: another bench .{mod}")
            if level >= 1 and any(n.startswith("_") for n in names):
                private.append(f"{path.name}: private {mod} {names}")
    assert private == []


@pytest.mark.parametrize("package", ["studies", "softdem", "ed_bed", "kinetic"])
def test_module_docstrings_are_at_most_40_lines(package):
    # a module's docstring says what it is and from which equations; the rest lives beside
    # the functions or in docs/
    base = ROOT.parent / package
    long = {str(p.relative_to(base)): len((ast.get_docstring(ast.parse(p.read_text())) or "")
                                           .splitlines())
            for p in sorted(base.rglob("*.py"))}
    assert {k: v for k, v in long.items() if v > 40} == {}


def test_every_observer_has_the_one_base():
    from studies.experiments.stability import MaxOverlap
    from studies.lab import DumpObserver, Observer, ProfileObserver, TracerObserver
    from studies.peers import CentreOfMass
    for cls in (ProfileObserver, DumpObserver, TracerObserver, CentreOfMass, MaxOverlap):
        assert issubclass(cls, Observer), cls
    obs = CentreOfMass()
    obs.values = [0.1, 0.2]
    again = CentreOfMass()
    again.load_state_dict(obs.state_dict())
    assert again.values == [0.1, 0.2]


def test_importing_the_studies_touches_no_global_state():
    # no eager import of the experiments, no matplotlib backend chosen for the user
    import subprocess
    import sys
    code = ("import sys, matplotlib; matplotlib.use('svg'); import studies; "
            "assert 'studies.experiments.paper' not in sys.modules, 'eager'; "
            "import studies.experiments.paper, studies.peers; "
            "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend(); "
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot'")
    env_root = str(ROOT.parent)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=env_root)
    assert r.returncode == 0, r.stderr
