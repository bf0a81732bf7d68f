"""finite-screw installed without extras: numpy alone, no numba, torch, scipy,
example-robot-data or peers.

The fixture builds the wheel from this checkout (``pip wheel --no-deps``, so
the packages that ``pyproject.toml`` lists are exactly what lands), unpacks it
into a fresh virtual environment whose site-packages holds numpy and nothing
else, and runs every check in a subprocess of that environment, from a folder
outside the repository. The heavy modules are therefore not merely blocked but
absent; ``test_the_environment_is_core_only`` checks that premise.

The references are independent of the code under test: poses are the 4x4
product of the URDF's ``<origin>`` and joint motions, written out below from
the URDF text, and Jacobians are central differences of that product.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
URDFS = sorted((REPO / "robots" / "urdf").glob("*.urdf"))
#: Modules that a core-only install must not have (numba's llvmlite included).
ABSENT = ("numba", "llvmlite", "torch", "scipy", "pinocchio", "pytorch_kinematics", "mujoco", "pydrake",
          "matplotlib", "tqdm", "dask", "cmeel")


# ---------------------------------------------------------------------- the environment


def _numpy_files() -> list[Path]:
    """numpy's package folder, its dist-info and its bundled libraries."""
    import importlib.metadata

    site = Path(np.__file__).resolve().parent.parent
    dist = importlib.metadata.distribution("numpy")
    info = Path(dist._path) if hasattr(dist, "_path") else None  # the dist-info folder
    files = [site / "numpy", site / "numpy.libs"]
    if info is None or not info.is_dir():
        info = next(site.glob(f"numpy-{np.__version__}.dist-info"))
    return [p for p in files + [info] if p.exists()]


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    """``run(code) -> CompletedProcess``: python code in the core-only environment."""
    root = tmp_path_factory.mktemp("core_only")
    src = root / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):  # LICENSE: pyproject's license-files
        shutil.copy(REPO / name, src / name)
    for name in ("finite_screw", "robots", "validation"):
        shutil.copytree(REPO / name, src / name, ignore=ignore)
    wheels = root / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels)],
        cwd=src, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = wheels.glob("finite_screw-*.whl")

    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               capture_output=True, text=True, check=True).stdout.strip())
    for path in _numpy_files():
        (site / path.name).symlink_to(path, target_is_directory=path.is_dir())
    import zipfile

    with zipfile.ZipFile(wheel) as z:  # installing a pure wheel is unpacking it
        z.extractall(site)
    work = root / "work"  # outside the repository: `import validation` must not find ./validation
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "FINITE_SCREW"))}

    def run(code: str, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(python), "-c", textwrap.dedent(code), *args], cwd=work, env=env,
                              capture_output=True, text=True, timeout=300)

    run.python, run.work, run.env = python, work, env
    return run


def _ok(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def test_the_environment_is_core_only(core):
    out = _ok(core(f"""
        import importlib.metadata, importlib.util, json, sys
        absent = {list(ABSENT)!r}
        try:
            importlib.metadata.distribution("example-robot-data")
            erd = True
        except importlib.metadata.PackageNotFoundError:
            erd = False
        print(json.dumps({{"present": [m for m in absent if importlib.util.find_spec(m)], "erd": erd,
                           "numpy": importlib.util.find_spec("numpy") is not None}}))
    """))
    seen = json.loads(out)
    assert seen == {"present": [], "erd": False, "numpy": True}


def test_the_wheel_holds_every_package_of_the_source_tree(core):
    """Every folder of finite_screw/ and validation/ (installed as
    finite_screw/validation) with Python files is in the install:
    ``pyproject.toml``'s package list is explicit, so a new subpackage must be added there."""
    expected = set()
    for folder, installed_as in (("finite_screw", "finite_screw"), ("validation", "finite_screw/validation")):
        for p in (REPO / folder).rglob("*.py"):
            if "__pycache__" not in p.parts:
                expected.add(str(Path(installed_as) / p.parent.relative_to(REPO / folder)))
    out = _ok(core("""
        import finite_screw, json, pathlib
        root = pathlib.Path(finite_screw.__file__).parent
        print(json.dumps(sorted({str(p.parent.relative_to(root.parent)) for p in root.rglob('*.py')})))
    """))
    missing = sorted(expected - set(json.loads(out)))
    assert not missing, f"not installed (add them to pyproject.toml's packages): {missing}"


# ---------------------------------------------------------------------- FK and Jacobians, numpy alone


def _rpy(r, p, y) -> np.ndarray:
    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    return rot(2, y) @ rot(1, p) @ rot(0, r)  # URDF: fixed-axis roll, pitch, yaw


def _axis_angle(s, a) -> np.ndarray:
    s = np.asarray(s, float) / np.linalg.norm(s)
    K = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def _quat_xyzw(q) -> np.ndarray:
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _T(R=np.eye(3), p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def reference_fk(urdf: Path, joint_names, q) -> dict[str, np.ndarray]:
    """``T_world_link`` of every link: the product of ``<origin>`` and joint motions
    from the root down, mimic followers following (``q_f = m q_leader + o``)."""
    root = ET.parse(urdf).getroot()
    values, k = {}, 0
    joints = {j.get("name"): j for j in root.findall("joint")}
    widths = {"floating": 7, "planar": 3, "fixed": 0}
    for name in joint_names:
        n = widths.get(joints[name].get("type"), 1)
        values[name] = q[k: k + n]
        k += n
    assert k == len(q)
    poses = {}
    children = {j.find("child").get("link"): j for j in joints.values()}
    links = [link.get("name") for link in root.findall("link")]

    def pose(link):
        if link in poses:
            return poses[link]
        j = children.get(link)
        if j is None:
            poses[link] = np.eye(4)
            return poses[link]
        o = j.find("origin")
        xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        a = j.find("axis")
        axis = np.array([float(x) for x in (a.get("xyz") if a is not None else "1 0 0").split()])
        kind, name = j.get("type"), j.get("name")
        mimic = j.find("mimic")
        if mimic is not None and name not in values:
            x = float(mimic.get("multiplier", 1)) * values[mimic.get("joint")][0] + float(mimic.get("offset", 0))
        elif kind != "fixed":
            x = values[name]
        if kind in ("revolute", "continuous"):
            motion = _T(_axis_angle(axis, float(np.squeeze(x))))
        elif kind == "prismatic":
            motion = _T(p=float(np.squeeze(x)) * axis / np.linalg.norm(axis))
        elif kind == "floating":
            motion = _T(_quat_xyzw(x[3:7]), x[:3])
        elif kind == "planar":
            assert np.allclose(axis, [0, 0, 1]), "the reference covers planes normal to z"
            motion = _T(_axis_angle([0, 0, 1], x[2]), [x[0], x[1], 0.0])
        else:
            motion = np.eye(4)
        poses[link] = pose(j.find("parent").get("link")) @ _T(_rpy(*rpy), xyz) @ motion
        return poses[link]

    return {link: pose(link) for link in links}


_EVALUATE = """
    import json, sys
    import numpy as np
    import finite_screw
    from finite_screw import Robot, robots
    urdf, backend, frame = sys.argv[1], sys.argv[2], sys.argv[3]
    robot = Robot.from_urdf(robots.test_urdf_path(urdf))
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi, size=(5, robot.nq))
    T = robot.forward_kinematics(q, backend=backend)
    J = {r: robot.jacobian(q, frame, r, backend=backend).tolist() for r in finite_screw.REFERENCES}
    print(json.dumps({"q": q.tolist(), "T": T.tolist(), "J": J, "frames": list(robot.frame_names),
                      "joints": list(robot.joint_names),
                      "blocks": [(j.type, j.q_index, j.v_index) for j in robot.joints],
                      "numba": "numba" in sys.modules, "torch": "torch" in sys.modules}))
"""

#: (URDF, the frame whose Jacobian is checked)
CASES = [("planar_2r", "tool"), ("tree_all_types", "tool"), ("tree_all_types", "finger_link")]


@pytest.fixture(scope="module")
def evaluated(core):
    out = {}
    for backend in ("auto", "numpy"):
        for urdf, frame in CASES:
            out[backend, urdf, frame] = json.loads(_ok(core(_EVALUATE, urdf, backend, frame)))
    return out


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize("urdf,frame", CASES)
def test_numba_and_torch_never_enter_sys_modules(evaluated, backend, urdf, frame):
    got = evaluated[backend, urdf, frame]
    assert (got["numba"], got["torch"]) == (False, False)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize("urdf,frame", CASES)
def test_fk_is_the_4x4_product(evaluated, backend, urdf, frame):
    got = evaluated[backend, urdf, frame]
    path = REPO / "robots" / "urdf" / f"{urdf}.urdf"
    for q, T in zip(np.array(got["q"]), np.array(got["T"])):
        ref = reference_fk(path, got["joints"], q)
        T_ref = np.array([ref[f] for f in got["frames"]])
        assert np.abs(T - T_ref).max() < 1e-12


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize("urdf,frame", CASES)
def test_jacobian_is_the_derivative_of_the_4x4_product(evaluated, backend, urdf, frame):
    """Columns of 1-DoF joints (where a velocity is dq) against central differences,
    in all three references: LOCAL_WORLD_ALIGNED = (dp/dq; w), WORLD = (dp/dq - w x p; w),
    LOCAL = (R^T dp/dq; R^T w), with w from dR R^T (docs/jacobians.md)."""
    got = evaluated[backend, urdf, frame]
    path = REPO / "robots" / "urdf" / f"{urdf}.urdf"
    h = 1e-6
    for n, q in enumerate(np.array(got["q"])):
        T = reference_fk(path, got["joints"], q)[frame]
        R, p = T[:3, :3], T[:3, 3]
        for kind, qi, vi in got["blocks"]:
            if kind not in ("revolute", "continuous", "prismatic"):
                continue
            dq = np.zeros_like(q)
            dq[qi] = h
            dT = (reference_fk(path, got["joints"], q + dq)[frame]
                  - reference_fk(path, got["joints"], q - dq)[frame]) / (2 * h)
            W = dT[:3, :3] @ R.T
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            v_point = dT[:3, 3]
            expected = {"local_world_aligned": np.r_[v_point, w],
                        "world": np.r_[v_point - np.cross(w, p), w],
                        "local": np.r_[R.T @ v_point, R.T @ w]}
            for reference, col in expected.items():
                J = np.array(got["J"][reference])[n]
                assert np.abs(J[:, vi] - col).max() < 1e-8, (reference, kind, qi)


_MJCF = """<mujoco><worldbody><body name="upper" pos="0 0 0.5"><joint name="j1" type="hinge" axis="0 0 1"/>
<body name="lower" pos="1 0 0"><joint name="j2" type="hinge" axis="0 1 0"/>
<site name="tip" pos="0.5 0 0"/></body></body></worldbody></mujoco>"""


def test_an_mjcf_loads_and_evaluates_without_extras(core):
    """The MJCF reader is standard library too: a two-hinge arm, FK of its tip against the product by hand."""
    out = _ok(core(f"""
        import json, sys
        import finite_screw
        robot = finite_screw.Robot.from_mjcf({_MJCF!r})
        T = robot.forward_kinematics([0.4, -0.7])
        print(json.dumps({{"frames": list(robot.frame_names), "T": T.tolist(),
                           "numba": "numba" in sys.modules}}))
    """))
    got = json.loads(out)
    assert got["numba"] is False
    T_tip = np.array(got["T"])[got["frames"].index("tip")]
    Rz = _T(_axis_angle([0, 0, 1], 0.4), [0, 0, 0.5])
    Ry = _T(_axis_angle([0, 1, 0], -0.7), [1, 0, 0])
    assert np.abs(T_tip - Rz @ Ry @ _T(p=[0.5, 0, 0])).max() < 1e-12


_SDF = """<sdf version="1.7"><model name="m"><link name="base"/><link name="arm"><pose>1 0 0 0 0 0</pose></link>
<link name="tip"><pose>1.5 0 0 0 0 0</pose></link>
<joint name="j" type="revolute"><parent>base</parent><child>arm</child><axis><xyz>0 0 1</xyz></axis></joint>
<joint name="t" type="fixed"><parent>arm</parent><child>tip</child></joint></model></sdf>"""


def test_an_sdf_loads_and_evaluates_without_extras(core):
    """So is the SDF reader: the arm turns about z through its origin (1, 0, 0); the tip is 0.5 further."""
    out = _ok(core(f"""
        import json, sys
        import finite_screw
        robot = finite_screw.Robot.from_sdf({_SDF!r})
        T = robot.forward_kinematics([0.6])
        print(json.dumps({{"frames": list(robot.frame_names), "T": T.tolist(),
                           "numba": "numba" in sys.modules}}))
    """))
    got = json.loads(out)
    assert got["numba"] is False
    T_tip = np.array(got["T"])[got["frames"].index("tip")]
    assert np.abs(T_tip - _T(p=[1, 0, 0]) @ _T(_axis_angle([0, 0, 1], 0.6)) @ _T(p=[0.5, 0, 0])).max() < 1e-12


# ---------------------------------------------------------------------- the harness package


def test_validation_is_only_a_subpackage(core):
    out = _ok(core("""
        import importlib.util, json
        import finite_screw.validation as v
        import finite_screw.validation.references
        print(json.dumps({"top": importlib.util.find_spec("validation") is not None,
                          "sub": v.__name__, "file": v.__file__}))
    """))
    seen = json.loads(out)
    assert seen["top"] is False
    assert seen["sub"] == "finite_screw.validation"
    assert str(REPO) not in seen["file"]  # the installed copy, not the checkout


# ---------------------------------------------------------------------- the command line


def _cli(core, *argv) -> subprocess.CompletedProcess:
    return core("import sys; from finite_screw.cli import main; sys.exit(main(sys.argv[1:]))", *argv)


@pytest.mark.parametrize("argv", [
    ["list"],
    ["fk", "panda"],
    ["validate", "--robots", "panda", "--configs", "2"],
    ["validate", "--robots", str(REPO / "robots" / "urdf" / "planar_2r.urdf"), "--configs", "2"],
    ["validate", "--robots", str(REPO / "robots" / "urdf" / "planar_2r.urdf"), "--peers", "pinocchio"],
    ["bench"],
    ["bench", "--suites", "core", "--robots", "panda"],
], ids=lambda a: " ".join(a[:3]).replace(str(REPO), ""))
def test_every_command_prints_the_install_advice_and_exits_2(core, argv, tmp_path):
    out = tmp_path / "out"
    proc = _cli(core, *argv, *(["--out", str(out)] if argv[0] in ("validate", "bench") else []))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "pip install 'finite-screw[validation]'" in proc.stderr
    assert proc.stderr.startswith(f"finite-screw {argv[0]}: ")
    assert not out.exists()  # nothing half-written


def test_fk_of_a_urdf_path_works_without_extras(core):
    path = REPO / "robots" / "urdf" / "planar_2r.urdf"
    proc = _cli(core, "fk", str(path), "--q", "0.5", "-0.25", "--frame", "tool")
    out = _ok(proc)
    # tool = Rz(0.5) [1, 0] + Rz(0.25) [0.8, 0]: the planar arm by hand.
    x = np.cos(0.5) + 0.8 * np.cos(0.25)
    y = np.sin(0.5) + 0.8 * np.sin(0.25)
    line = next(s for s in out.splitlines() if s.startswith("xyz"))
    xyz = np.array(line.split("[")[1].split("]")[0].split(), float)
    assert np.abs(xyz - [x, y, 0.0]).max() < 1e-6  # printed to 6 decimals
