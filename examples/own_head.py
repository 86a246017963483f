"""A head of your own: describe it, write its URDF, compute its workspace and thresholds.

Run: .venv/bin/python examples/own_head.py [OUT_DIR]
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import powerhead as ph


def main(out: Path) -> None:
    # A slightly larger platform and a longer stroke than the paper's head.
    head = ph.Head(
        name="my_head",
        a=0.27,
        b=0.27,
        e=0.50,
        l=0.10,
        limits=ph.Limits(q_min=0.42, q_max=0.95, delta_min=0.16, z_tool_max=1.30),
    )
    ph.save_head(head, out / "my_head.toml")
    assert ph.load_head(out / "my_head.toml") == head
    ph.write_urdf(head, out / "my_head.urdf")
    assert ph.head_from_urdf(out / "my_head.urdf") == head

    ws = ph.compute_workspace(head, "coarse")
    print(
        f"z_platform {ws.z[0]:.3f}..{ws.z[-1]:.3f} m, dexterous θ_max "
        f"{math.degrees(float(max(t for t in ws.dexterous_theta_max if t == t))):.1f}°"
    )
    box = ph.OperatingBox(0.65, 0.78, math.radians(35.0))
    t = ph.derive_thresholds(head, box)
    print(
        f"Q_min {t.Q_min:.6f} m, Q_max {t.Q_max:.6f} m, Q'_max {t.Qp_max:.6f} m over {box.describe()}"
    )


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    target.mkdir(parents=True, exist_ok=True)
    main(target)
