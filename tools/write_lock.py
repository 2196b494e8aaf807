"""Write requirements/lock.txt from the current venv (run by `make lock`).

Skips the egg-info pseudo-distributions that the ROS wheels carry inside
(rclpy==7.1.5, std_msgs==5.3.6, ...): they are not installable PyPI names, so a
raw `pip freeze` is not a usable lock (see ROS2_PYPI.md, pitfalls).
"""

from __future__ import annotations

import argparse
import importlib.metadata as md

OWN = {"residual-estimator-ros", "residual_estimator_ros", "residual-estimator-msgs"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default="requirements/lock.txt", help="lock file to write")
    out = ap.parse_args(argv).out
    pins: dict[str, str] = {}
    for dist in md.distributions():
        name = dist.metadata["Name"]
        path = str(getattr(dist, "_path", ""))
        if not name or name.lower().replace("_", "-") in OWN or path.endswith(".egg-info"):
            continue
        pins[name] = dist.version
    lines = ["# Full pin set of .venv (Python 3.11, x86_64); regenerate with `make lock`.",
             "# Used as a constraints file: pip install -c requirements/lock.txt -r requirements/*.txt"]
    lines += [f"{n}=={v}" for n, v in sorted(pins.items(), key=lambda kv: kv[0].lower())]
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
