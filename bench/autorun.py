"""Drive AUTO-07p (as built by the PyPI package ``bifpy``) on the equation files in bench/auto/.

bifpy compiles AUTO-07p's Fortran engine when it is installed and ships, next to its ctypes
library, exactly what the classic command-line AUTO needs to run a hand-written equation file:
``_lib/main.o`` (AUTO's own ``PROGRAM AUTO`` front end), ``_lib/libbifpy.a`` (the engine) and
``_lib/include``. bifpy itself uses these for its ``transpile=True`` path; here they run our own
``.f90`` files and ``c.*`` constants files unchanged, the way AUTO's ``@r`` does:

    gfortran -c -I _lib/include model.f90 && gfortran -o model.exe _lib/main.o model.o _lib/libbifpy.a
    cp c.name fort.2 ; [cp s.previous fort.3] ; ./model.exe  ->  fort.7 (b.*), fort.8 (s.*), fort.9 (d.*)

Every run happens in a temporary directory (AUTO writes fort.* in its cwd).
"""

from __future__ import annotations

import math
import pathlib
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

from cdpr_stability.rosenv import child_environment

# AUTO and gfortran use no DDS, but every process the project starts gets the loopback environment.
_TOOL_ENV = child_environment(0)

AUTO_DIR = pathlib.Path(__file__).resolve().parent / "auto"

# AUTO-07p's ATYPES table (auto/src/support.f90), indexed by MOD(ITP, 10).
_ATYPES = {-9: "MX", -8: "R4", -7: "R3", -6: "R2", -5: "R1", -4: "UZ", -3: "ZH", -2: "CP", -1: "BT",
           0: "", 1: "BP", 2: "LP", 3: "HB", 4: "", 5: "LP", 6: "BP", 7: "PD", 8: "TR", 9: "EP"}
_SPECIAL_ITP = {-32: "GH", 28: "LPD", 78: "LPD", 23: "LTR", 83: "LTR", 77: "PTR", 87: "PTR", 88: "TTR"}


class AutoUnavailable(RuntimeError):
    """bifpy / gfortran missing: run `bash bench/setup_auto.sh`."""


def point_type(itp: int) -> str:
    """AUTO's TY name for a fort.7 TY number (support.f90 LBTYPE)."""
    if itp in _SPECIAL_ITP:
        return _SPECIAL_ITP[itp]
    return _ATYPES.get(int(math.fmod(itp, 10)), "?")


def bifpy_lib() -> pathlib.Path:
    """bifpy's _lib directory with main.o, libbifpy.a and include/."""
    try:
        import bifpy.auto  # noqa: F401  (the package must import: its ctypes library loads)
    except Exception as exc:  # pragma: no cover - environment dependent
        raise AutoUnavailable(f"bifpy is not importable ({exc!r}); run `bash bench/setup_auto.sh`") from exc
    lib = pathlib.Path(bifpy.auto.__file__).resolve().parent / "_lib"
    missing = [n for n in ("main.o", "libbifpy.a", "include") if not (lib / n).exists()]
    if missing:
        raise AutoUnavailable(f"bifpy's {lib} lacks {missing}; reinstall with bash bench/setup_auto.sh")
    if shutil.which("gfortran") is None:
        raise AutoUnavailable("gfortran not on PATH; run `bash bench/setup_auto.sh`")
    return lib


@dataclass
class Row:
    """One fort.7 row."""

    branch: int
    pt: int
    itp: int
    label: int
    values: dict[str, float]

    @property
    def ty(self) -> str:
        return point_type(self.itp)


@dataclass
class RunResult:
    name: str
    rows: list[Row]
    wall_s: float          # wall time of the AUTO executable (process start to exit)
    auto_total_s: float    # AUTO's own "Total Time" line
    stdout: str
    workdir: pathlib.Path
    columns: list[str] = field(default_factory=list)

    @property
    def n_points(self) -> int:
        return len(self.rows)

    def special(self, *types: str) -> list[Row]:
        return [r for r in self.rows if r.label > 0 and r.ty in types]


def _column_names(tokens: list[str]) -> list[str]:
    """fort.7 header tokens to column names: periodic runs head their columns ``MAX x`` / ``MIN x``
    (``MAX U(1)`` without unames), two tokens for one column."""
    cols: list[str] = []
    for tok in tokens:
        if cols and cols[-1] in ("MAX", "MIN"):
            cols[-1] += " " + tok
        else:
            cols.append(tok)
    return cols


def parse_fort7(path: pathlib.Path) -> tuple[list[str], list[Row]]:
    """Rows of a fort.7 (b.*) file; column names from its last header line."""
    cols: list[str] = []
    rows: list[Row] = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "0":
            if len(parts) > 4 and parts[1:4] == ["PT", "TY", "LAB"]:
                cols = _column_names(parts[4:])
            continue
        br, pt, itp, lab = (int(v) for v in parts[:4])
        vals = [float(v) for v in parts[4:]]
        rows.append(Row(br, abs(pt), itp, lab, dict(zip(cols, vals))))
    return cols, rows


class AutoModel:
    """One equation file compiled once; runs constants files against it in a temp dir."""

    def __init__(self, equation: str, workroot: pathlib.Path | None = None):
        self.lib = bifpy_lib()
        self._tmp = tempfile.TemporaryDirectory(prefix=f"auto_{equation}_", dir=workroot)
        self.dir = pathlib.Path(self._tmp.name)
        src = self.dir / f"{equation}.f90"
        shutil.copy(AUTO_DIR / f"{equation}.f90", src)
        self.exe = self.dir / f"{equation}.exe"
        t0 = time.perf_counter()
        _check(["gfortran", "-O2", "-c", "-I", str(self.lib / "include"), "-o", str(self.dir / f"{equation}.o"),
                str(src)], self.dir)
        _check(["gfortran", "-O2", "-o", str(self.exe), str(self.lib / "main.o"), str(self.dir / f"{equation}.o"),
                str(self.lib / "libbifpy.a")], self.dir)
        self.compile_s = time.perf_counter() - t0
        self.object = self.dir / f"{equation}.o"
        self.runs: dict[str, RunResult] = {}

    def run(self, constants: str, restart_from: str | None = None) -> RunResult:
        """Run c.<constants> (restart file: the fort.8 of an earlier run, as AUTO's s.<name>)."""
        wd = self.dir / constants
        wd.mkdir()
        shutil.copy(AUTO_DIR / f"c.{constants}", wd / "fort.2")
        if restart_from is not None:
            shutil.copy(self.runs[restart_from].workdir / "fort.8", wd / "fort.3")
        t0 = time.perf_counter()
        proc = subprocess.run([str(self.exe)], cwd=wd, capture_output=True, text=True, env=_TOOL_ENV)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"AUTO run c.{constants} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
        total = float("nan")
        for line in proc.stdout.splitlines():
            if line.strip().startswith("Total Time"):
                total = float(line.split()[-1])
        cols, rows = parse_fort7(wd / "fort.7")
        res = RunResult(constants, rows, wall, total, proc.stdout, wd, cols)
        self.runs[constants] = res
        return res

    def cleanup(self) -> None:
        self._tmp.cleanup()


def _check(cmd: list[str], cwd: pathlib.Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=_TOOL_ENV)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}")


def evaluate_func(model: AutoModel, ndim: int, u, par) -> tuple[list[float], list[list[float]], list[list[float]]]:
    """Call the equation file's FUNC(IJAC=2) through bench/auto/check_func.f90: (F, DFDU, DFDP)."""
    exe = model.dir / "check_func.exe"
    if not exe.exists():
        shutil.copy(AUTO_DIR / "check_func.f90", model.dir / "check_func.f90")
        _check(["gfortran", "-O2", "-o", str(exe), str(model.dir / "check_func.f90"), str(model.object)], model.dir)
    npar = len(par)
    text = f"{ndim} {npar}\n" + " ".join(repr(float(v)) for v in u) + "\n" + " ".join(repr(float(v)) for v in par) + "\n"
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, cwd=model.dir, env=_TOOL_ENV)
    if proc.returncode != 0:
        raise RuntimeError(f"check_func failed: {proc.stderr}")
    nums = [float(v) for v in proc.stdout.split()]
    f = nums[:ndim]
    dfdu = [[nums[ndim + i + ndim * j] for j in range(ndim)] for i in range(ndim)]  # column-major
    off = ndim + ndim * ndim
    dfdp = [[nums[off + i + ndim * j] for j in range(npar)] for i in range(ndim)]
    return f, dfdu, dfdp
