"""README.md is a front page whose examples run as written.

Each ```python block is cut out of README.md and executed in a fresh
namespace, as a reader would paste it, on the files ``make test`` installs
(example-robot-data's robots, the peers, torch). Each ```bash block's
``finite-screw SUBCOMMAND`` must name a real subcommand (``SUBCOMMAND --help``
exits 0), and the front page stays short and free of figures a later run
would make stale (results/README.md, generated, carries those).
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from finite_screw.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
TEXT = README.read_text(encoding="utf-8")
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
PYTHON = [code for lang, code in BLOCK.findall(TEXT) if lang == "python"]
SHELL = [code for lang, code in BLOCK.findall(TEXT) if lang in ("bash", "sh", "shell")]


def _commands():
    """Every ``finite-screw ...`` line of the shell blocks, as argv lists (comments dropped)."""
    out = []
    for code in SHELL:
        for line in code.splitlines():
            argv = shlex.split(line, comments=True)
            if argv and argv[0] == "finite-screw":
                out.append(argv[1:])
    return out


def test_the_front_page_is_short_and_has_the_three_examples():
    assert len(TEXT.splitlines()) <= 300
    assert len(PYTHON) >= 3
    joined = "\n".join(PYTHON)
    # FK / Jacobian on a registry robot, the validation harness, the drop-in (with its imports).
    assert 'robots.load("panda")' in joined and "jacobian(" in joined
    assert "finite_screw.validation" in joined
    assert "import torch" in joined and "compat.pytorch_kinematics" in joined


@pytest.mark.parametrize("index", range(len(PYTHON)))
def test_python_block_runs_as_written(index, capsys):
    code = PYTHON[index]
    # The reader has no model file of their own at hand: the blocks name registry robots only.
    assert not re.search(r"""["'][\w/.-]+\.(urdf|xml|sdf)["']""", code), "a file the reader does not have"
    namespace: dict = {"__name__": "__readme__"}
    exec(compile(code, f"README.md python block {index}", "exec"), namespace)


#: The user-facing docs pages that moved out of the README: their examples run too.
DOCS = ("conventions.md", "pytorch_kinematics.md", "adapters.md")
DOC_BLOCKS = [(page, k, code) for page in DOCS
              for k, (lang, code) in enumerate(BLOCK.findall((REPO / "docs" / page).read_text(encoding="utf-8")))
              if lang == "python"]


@pytest.mark.parametrize("page,index,code", DOC_BLOCKS, ids=[f"{p}-{k}" for p, k, _ in DOC_BLOCKS])
def test_docs_python_block_runs_as_written(page, index, code):
    exec(compile(code, f"docs/{page} block {index}", "exec"), {"__name__": "__docs__"})


def test_the_fk_example_agrees_with_pinocchio():
    """The first example's results, against an independent reference: Pinocchio's hand pose and
    WORLD Jacobian (columns mapped by joint name)."""
    from finite_screw import robots

    code = PYTHON[0]
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(code, "README.md python block 0", "exec"), namespace)
    panda, q, T, J = (namespace[k] for k in ("panda", "q", "T_world_frames", "J_world"))
    assert T.shape == (len(q), len(panda.frame_names), 4, 4) and J.shape == (len(q), 6, panda.nv)
    # Pinocchio is the independent reference for the hand's pose and its world Jacobian.
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(robots.urdf_path("panda")))
    data = model.createData()
    fid = model.getFrameId("panda_hand")
    cols = [model.joints[model.getJointId(n)].idx_v for n in panda.joint_names]
    i = panda.frame_names.index("panda_hand")
    for k in range(5):
        qp = np.zeros(model.nq)
        for name, x in zip(panda.joint_names, q[k]):
            qp[model.joints[model.getJointId(name)].idx_q] = x
        pin.framesForwardKinematics(model, data, qp)
        np.testing.assert_allclose(T[k, i], data.oMf[fid].homogeneous, atol=1e-12)
        J_pin = pin.computeFrameJacobian(model, data, qp, fid, pin.ReferenceFrame.WORLD)
        np.testing.assert_allclose(J[k], J_pin[:, cols], atol=1e-12)


def test_shell_blocks_name_real_subcommands():
    commands = _commands()
    assert commands, "the README shows no finite-screw command"
    known = set(build_parser()._subparsers._group_actions[0].choices)
    for argv in commands:
        if argv in ([], ["--help"]):
            continue
        assert argv[0] in known, f"finite-screw {argv[0]}: no such subcommand ({sorted(known)})"
    for sub in sorted({argv[0] for argv in commands if argv and argv[0] in known}):
        with contextlib.redirect_stdout(io.StringIO()), pytest.raises(SystemExit) as exc:
            main([sub, "--help"])
        assert exc.value.code == 0, sub


def test_shell_blocks_options_parse():
    """Every option a README command line uses is one its subcommand takes (parsed, not run)."""
    parser = build_parser()
    for argv in _commands():
        if argv in ([], ["--help"]):
            continue
        parser.parse_args(argv)


def test_the_cli_names_every_peer():
    text = build_parser().description
    for peer in ("Pinocchio", "pytorch-kinematics", "MuJoCo", "Drake"):
        assert peer in text


def test_no_figure_that_a_later_run_makes_stale():
    """Timings, ratios, counts of passed tests, dates: they belong in results/README.md."""
    stale = [r"\d+(\.\d+)?\s*(s|ms|us|µs|min|minutes)\b", r"\d+(\.\d+)?x\b", r"\b\d+ passed\b",
             r"\b20\d\d-\d\d-\d\d\b", r"\b\d+ robots\b"]
    prose = BLOCK.sub("", TEXT)  # the examples' own numbers (batch sizes, shapes) are not results
    found = [m.group(0) for pattern in stale for m in re.finditer(pattern, prose)]
    assert not found, found
    assert "<!-- summary:" not in TEXT  # the generated summary moved to results/README.md


def test_the_links_resolve():
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", TEXT)
    assert "results/README.md" in links and "docs/README.md" in links
    broken = [t for t in links if "://" not in t and not (REPO / t).exists()]
    assert not broken, broken
