"""A colcon build of both packages gives the same `ros2 run` layout as the pip install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_layout import EXECUTABLES, ROOT  # noqa: E402

COLCON = Path(sys.prefix) / "bin" / "colcon"


@pytest.mark.skipif(not COLCON.exists(), reason="colcon is installed by requirements/dev.txt")
def test_colcon_build_layout(tmp_path, ros_env):
    env = dict(ros_env, AMENT_PREFIX_PATH=sys.prefix, PATH=f"{Path(sys.prefix) / 'bin'}:{os.environ['PATH']}")
    result = subprocess.run(
        [str(COLCON), "build", "--base-paths", str(ROOT), str(ROOT / "msg_defs"),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
         "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    install = tmp_path / "install"
    prefix = install / "cdpr_stability"
    assert (prefix / "share/ament_index/resource_index/packages/cdpr_stability").is_file()
    assert (prefix / "share/cdpr_stability/package.xml").is_file()
    assert (install / "cdpr_stability_msgs/share/ament_index/resource_index/packages/cdpr_stability_msgs").is_file()
    site = [str(p) for p in install.glob("*/lib/python3.11/site-packages")]
    run_env = dict(env, PYTHONPATH=os.pathsep.join(site))
    for name in EXECUTABLES:
        executable = prefix / "lib/cdpr_stability" / name
        assert executable.is_file() and os.access(executable, os.X_OK), executable
        started = subprocess.run([str(executable), "--help"], env=run_env, capture_output=True, text=True, timeout=60)
        assert started.returncode == 0, (name, started.stderr[-2000:])
    shutil.rmtree(tmp_path / "build", ignore_errors=True)
