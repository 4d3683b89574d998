"""Exit 0 when MuJoCo can render headless (EGL, else OSMesa); used by `make setup`."""

import os
import subprocess
import sys

PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 8, 8)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "r.render()\n"
)


def main() -> int:
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend)
        if subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True).returncode == 0:
            print(f"headless rendering: {backend}")
            return 0
    print("no headless OpenGL backend (EGL or OSMesa) works", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
