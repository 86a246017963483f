"""Every command on bad input of every class: each case ends in exit 2 with exactly one line on
stderr, or in a correct verdict (exit 0 or 1), never in a traceback; each runs in its own
process under a memory limit (2 GiB of address space) and a time limit."""

from __future__ import annotations

import json
import os
import resource
import socket
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from conftest import DATA

MEMORY = 2 * 2**30
SECONDS = 60
POSE = ["--z-platform", "0.7", "--theta-deg", "10", "--psi-deg", "0"]


def _limits() -> None:  # in the child, before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def _files(d: Path) -> dict[str, Path]:
    f = {
        "afile": d / "afile",
        "adir": d / "adir",
        "empty": d / "empty.csv",
        "binary": d / "binary.csv",
        "wrongcols": d / "wrongcols.csv",
        "legs": d / "legs.csv",
        "legs_nan": d / "legs_nan.csv",
        "legs_one_out": d / "legs_one_out.csv",
        "poses": d / "poses.csv",
        "poses_huge": d / "poses_huge.csv",
        "ik_poses": d / "ik_poses.csv",
        "replay_huge": d / "replay_huge.csv",
        "replay_long": d / "replay_long.csv",
        "fifo": d / "fifo",
        "nul_head": d / "nul_head.toml",
        "big_head": d / "big_head.toml",
        "dead_head": d / "dead_head.toml",
        "binary_ngc": d / "binary.ngc",
        "bad_spec": d / "bad_spec.toml",
        "huge_int_head": d / "huge_int_head.toml",
        "huge_phi_head": d / "huge_phi_head.toml",
        "huge_machine_head": d / "huge_machine_head.toml",
        "deep_array_head": d / "deep_array_head.toml",
        "deep_table_head": d / "deep_table_head.toml",
        "huge_bound_spec": d / "huge_bound_spec.toml",
        "legs_underscore": d / "legs_underscore.csv",
        "legs_twice": d / "legs_twice.csv",
        "legs_big_cell": d / "legs_big_cell.csv",
        "fifo_base_spec": d / "fifo_base_spec.toml",
        "zero_base_spec": d / "zero_base_spec.toml",
        "good_spec": d / "good_spec.toml",
        "resume_latin1": d / "resume_latin1",
        "resume_nul": d / "resume_nul",
        "resume_fifo": d / "resume_fifo",
        "existing": d / "existing",
        "bad_inertia": d / "bad_inertia.urdf",
        "z_zero_5": d / "z_zero_5.toml",
        "legs_max": d / "legs_max.csv",
        "legs_over": d / "legs_over.csv",
        "meas_mm_as_m": d / "meas_mm_as_m.csv",
        "joints_deep": d / "joints_deep.toml",
        "joints_ok": d / "joints_ok.toml",
    }
    f["afile"].write_text("x")
    f["adir"].mkdir()
    f["empty"].write_text("")
    f["binary"].write_bytes(bytes(range(256)) * 20)
    f["binary_ngc"].write_bytes(b"\x00\xff\xfe" * 100)
    f["wrongcols"].write_text("a,b\n1,2\n")
    f["legs"].write_text("q1,q2,q3\n0.6269,0.8121,0.8123\n")
    f["legs_nan"].write_text("q1,q2,q3\nnan,0.7,0.7\n0.7,inf,0.7\n")
    f["legs_one_out"].write_text("q1,q2,q3\n0.6269,0.8121,0.8123\n0.2,0.7,0.7\n0.7,0.7,0.7\n")
    f["poses"].write_text("z_platform,theta_deg,psi_deg\n0.65,0,0\n0.70,30,90\n")
    f["poses_huge"].write_text("z_platform,theta_deg,psi_deg\n1e308,0,0\n0.70,30,90\n")
    f["ik_poses"].write_text("z_platform,theta_deg,psi_deg\n0.65,0,0\n")
    f["replay_huge"].write_text(
        "t,q1,q2,q3\n0,0.6269,0.8121,0.8123\n0.01,1e308,0.8121,0.8123\n0.02,0.6269,0.8121,0.8123\n"
    )
    rows = "\n".join(f"{k * 1e-3},0.6269,0.8121,0.8123" for k in range(200_000))
    f["replay_long"].write_text("t,q1,q2,q3\n" + rows + "\n")
    os.mkfifo(f["fifo"])
    head = DATA.parent.parent / "powerhead-head.toml"
    del head
    from powerhead.robot import head_file
    from powerhead.robot.head import Head

    text = head_file.dumps(Head())
    f["nul_head"].write_text(text.replace('name = "paper"', 'name = "pa\\u0000per"'))
    f["big_head"].write_text(
        text.replace("a = 0.25", "a = 1000000.0").replace("b = 0.25", "b = 1000000.0")
    )
    f["dead_head"].write_text(text.replace("delta_min = 0.15", "delta_min = 1.0"))
    f["bad_spec"].write_text("[parameters]\na = [1, 0]\n")
    # Numbers past float, and nesting deeper than a parser's recursion.
    huge = "1" + "0" * 400
    f["huge_int_head"].write_text(text.replace("a = 0.25", f"a = {huge}"))
    f["huge_phi_head"].write_text(text.replace("phi_deg = [-90.0,", f"phi_deg = [{huge},"))
    f["huge_machine_head"].write_text(text + f"\n[machine]\ntx_min = -{huge}\n")
    f["deep_array_head"].write_text(text + "\nx = " + "[" * 60_000 + "]" * 60_000 + "\n")
    f["deep_table_head"].write_text(text + "\nx = " + "{a = " * 5_000 + "1" + "}" * 5_000 + "\n")
    f["huge_bound_spec"].write_text(f"[parameters]\na = [0.2, {huge}]\n")
    # Numbers that Python's float() reads too generously, two columns of one name, a cell
    # over the csv module's field limit.
    f["legs_underscore"].write_text("q1,q2,q3\n0_6269,0.8121,0.8123\n")
    f["legs_twice"].write_text("q1,q2,q3,q1\n0.6269,0.8121,0.8123,0.2\n")
    f["legs_big_cell"].write_text("q1,q2,q3\n0.6269,0.8121," + "1" * 200_000 + "\n")
    # Design sweeps: a base head that is a FIFO or a device; results to resume that are not a
    # results table; results that exist without --resume (refused before any cluster starts).
    sweep = (
        "[sampling]\nmethod = 'grid'\npoints = 2\n[parameters]\na = [0.24, 0.26]\n"
        "[objectives]\nmaximize = ['dexterous_volume_l']\n"
    )
    f["fifo_base_spec"].write_text(f"[base]\nhead = '{f['fifo']}'\n" + sweep)
    f["zero_base_spec"].write_text("[base]\nhead = '/dev/zero'\n" + sweep)
    f["good_spec"].write_text(sweep)
    for key, data in (("resume_latin1", b"id,a\n\xe9\xe8\n"), ("resume_nul", b"id,a\n\0\n")):
        f[key].mkdir()
        (f[key] / "results.csv").write_bytes(data)
    f["resume_fifo"].mkdir()
    os.mkfifo(f["resume_fifo"] / "results.csv")
    # A machine whose home pose is outside the head's workspace: no export that cannot run.
    f["z_zero_5"].write_text(text + "\n[machine]\nz_zero = 5.0\n")
    # A URDF whose inertia is not a number.
    from powerhead.robot.urdf_writer import urdf_string

    f["bad_inertia"].write_text(urdf_string(Head()).replace('ixx="', 'ixx="abc', 1))
    # The most rows a table may have (read, and checked, under the memory limit), and more.
    from powerhead.app.files.table_io import MAX_ROWS

    row = "0.6269,0.8121,0.8123\n"
    f["legs_max"].write_text("q1,q2,q3\n" + row * MAX_ROWS)
    f["legs_over"].write_text("q1,q2,q3\n" + row * (MAX_ROWS + 5000))
    f["existing"].mkdir()
    (f["existing"] / "results.csv").write_text("id\n")
    # Calibration: readings in mm under an _m header; heads as built, one valid and one nested
    # deep.
    header = "rho1_mm,rho2_mm,rho3_mm,x_mm,y_mm,z_mm\n"
    f["meas_mm_as_m"].write_text(header.replace("_mm", "_m") + "700,700,700,0,0,1200\n" * 12)
    from powerhead.robot.as_built import drawing_joints
    from powerhead.robot.head_file import dumps

    built = dumps(Head(), None, drawing_joints(Head()))
    f["joints_ok"].write_text(built.replace("leg_offset = [0.0", "leg_offset = [0.0001"))
    f["joints_deep"].write_text(
        built.replace("leg_offset = [0.0", "leg_offset = [" + "[" * 50_000 + "]" * 50_000)
    )
    return f


def _cases(f: dict[str, Path], d: Path) -> list[tuple[str, list[str], set[int]]]:
    helix = str(DATA / "nc" / "helix.ngc")
    good = str(f["good_spec"])
    out = lambda name: str(d / "out" / name)  # noqa: E731
    bad = {2}
    verdict = {0, 1}
    return [
        # 1. output paths that cannot be used
        ("head into a dir", ["head", "--out", str(f["adir"])], bad),
        ("urdf under a file", ["urdf", "--out", str(f["afile"] / "x.urdf")], bad),
        (
            "workspace into /proc",
            ["workspace", "--resolution", "coarse", "--out", "/proc/powerhead-x"],
            bad,
        ),
        ("report into a file", ["report", "--out", str(f["afile"]), "--resolution", "coarse"], bad),
        (
            "export-check into a dir",
            ["export-check", "--lang", "c", "--method", "paper", "--out", str(f["adir"])],
            bad,
        ),
        ("check --out a dir", ["check", "--legs", str(f["legs"]), "--out", str(f["adir"])], bad),
        ("replay into a file", ["replay", str(f["legs"]), "--out", str(f["afile"])], bad),
        ("view --html a dir", ["view", *POSE, "--html", str(f["adir"])], bad),
        ("nc into a file", ["nc", helix, "--out", str(f["afile"])], bad),
        ("ik into /sys", ["ik", "--poses", str(f["ik_poses"]), "--out", "/sys/powerhead.csv"], bad),
        (
            "fk under a file",
            ["fk", "--legs", str(f["legs"]), "--out", str(f["afile"] / "y.csv")],
            bad,
        ),
        ("design into a file", ["design", str(f["bad_spec"]), "--out", str(f["afile"])], bad),
        # 2. unbounded work
        ("path tiny step", ["path", str(f["poses"]), "--step-mm", "1e-6"], bad),
        ("path huge head", ["path", str(f["poses"]), "--head", str(f["big_head"])], bad | verdict),
        (
            "view long replay",
            ["view", "--replay", str(f["replay_long"]), "--html", out("long.html")],
            {0},
        ),
        ("nc tiny step", ["nc", helix, "--step-mm", "1e-9"], bad),
        ("evaluate huge samples", ["evaluate", "--samples", "100000000000"], bad),
        ("validate huge poses", ["validate", "--poses", "100000000000"], bad),
        # 3. out of range, degenerate
        ("thresholds, no box", ["thresholds"], {0}),
        ("thresholds tiny theta", ["thresholds", "--theta-max-deg", "1e-300"], bad),
        ("validate seed -1", ["validate", "--seed", "-1"], bad),
        ("evaluate seed -1", ["evaluate", "--seed", "-1"], bad),
        ("report samples 0", ["report", "--samples", "0", "--out", out("r0")], bad),
        ("path z 1e308", ["path", str(f["poses_huge"])], bad),
        ("ik z 1e200", ["ik", "--z-platform", "1e200", "--theta-deg", "0", "--psi-deg", "0"], bad),
        ("ik z nan", ["ik", "--z-platform", "nan", "--theta-deg", "0", "--psi-deg", "0"], bad),
        ("view seconds nan", ["view", *POSE, "--seconds", "nan"], bad),
        ("view warn band -1", ["view", *POSE, "--warn-band", "-1", "--html", out("v.html")], bad),
        ("view port 99999", ["view", *POSE, "--port", "99999", "--seconds", "1"], bad),
        (
            "head name with NUL",
            ["urdf", "--head", str(f["nul_head"]), "--out", out("nul.urdf")],
            bad,
        ),
        ("fk inf", ["fk", "--q", "inf", "0.7", "0.7"], bad),
        ("fk negative", ["fk", "--q", "-1", "0.5", "0.5"], bad),
        ("check huge legs", ["check", "--q", "1e308", "1e308", "1e308"], bad | {1}),
        (
            "check nan legs file",
            ["check", "--legs", str(f["legs_nan"]), "--out", out("nan.csv")],
            bad | {0},
        ),
        (
            "replay warn band 0",
            ["replay", str(f["legs"]), "--out", out("rp0"), "--warn-band", "0"],
            bad,
        ),
        ("nc bad tool", ["nc", helix, "--tool", "x"], bad),
        # 4. protected sets that hold no pose
        (
            "paper check, empty box",
            [
                "check",
                "--method",
                "paper",
                "--z-platform-range",
                "10",
                "20",
                "--theta-max-deg",
                "30",
                "--q",
                "10",
                "10",
                "10",
            ],
            bad,
        ),
        (
            "export-check, empty box",
            [
                "export-check",
                "--lang",
                "c",
                "--method",
                "paper",
                "--z-platform-range",
                "10",
                "20",
                "--theta-max-deg",
                "30",
                "--out",
                out("e.c"),
            ],
            bad,
        ),
        ("thresholds, dead head", ["thresholds", "--head", str(f["dead_head"])], bad),
        (
            "export-linuxcnc, dead head",
            ["export-linuxcnc", "--head", str(f["dead_head"]), "--out", out("lc")],
            bad,
        ),
        ("export-linuxcnc into a file", ["export-linuxcnc", "--out", str(f["afile"])], bad),
        (
            "export-check, dead head",
            [
                "export-check",
                "--head",
                str(f["dead_head"]),
                "--lang",
                "c",
                "--method",
                "paper",
                "--out",
                out("d.c"),
            ],
            bad,
        ),
        (
            "certified, dead head",
            [
                "check",
                "--head",
                str(f["dead_head"]),
                "--method",
                "certified",
                "--q",
                "0.7",
                "0.7",
                "0.7",
            ],
            bad,
        ),
        # 5. bad data in the middle of a pipeline: FAULT, and a summary
        ("replay with 1e308", ["replay", str(f["replay_huge"]), "--out", out("rph")], {0}),
        # 8. small cases, types and files
        ("FIFO as --head", ["check", "--head", str(f["fifo"]), "--q", "0.7", "0.7", "0.7"], bad),
        ("FIFO as --legs", ["check", "--legs", str(f["fifo"]), "--out", out("fifo.csv")], bad),
        (
            "fk batch, one row out",
            ["fk", "--legs", str(f["legs_one_out"]), "--out", out("fk.csv")],
            {0},
        ),
        ("empty legs", ["check", "--legs", str(f["empty"]), "--out", out("e.csv")], bad),
        ("binary legs", ["check", "--legs", str(f["binary"]), "--out", out("b.csv")], bad),
        ("wrong columns", ["check", "--legs", str(f["wrongcols"]), "--out", out("w.csv")], bad),
        ("empty replay", ["replay", str(f["empty"]), "--out", out("re")], bad),
        ("binary path", ["path", str(f["binary"])], bad),
        ("binary program", ["nc", str(f["binary_ngc"])], bad),
        ("binary head", ["head", "--head", str(f["binary"])], bad),
        ("bad design spec", ["design", str(f["bad_spec"]), "--out", out("ds")], bad),
        ("empty ik poses", ["ik", "--poses", str(f["empty"]), "--out", out("ik.csv")], bad),
        ("two legs", ["check", "--q", "0.7", "0.7"], bad),
        # 9. numbers: past float, nested too deep, read too generously
        *(
            (f"head {k}", ["check", "--head", str(f[k]), "--q", "0.7", "0.7", "0.7"], bad)
            for k in (
                "huge_int_head",
                "huge_phi_head",
                "deep_array_head",
                "deep_table_head",
            )
        ),
        ("machine huge tx_min", ["nc", helix, "--head", str(f["huge_machine_head"])], bad),
        ("spec huge bound", ["design", str(f["huge_bound_spec"]), "--out", out("hb")], bad),
        ("legs 0_6269", ["check", "--legs", str(f["legs_underscore"]), "--out", out("u.csv")], bad),
        ("--q 0_6269", ["check", "--q", "0_6269", "0.8121", "0.8123"], bad),
        ("legs q1 twice", ["check", "--legs", str(f["legs_twice"]), "--out", out("t.csv")], bad),
        ("legs 200 kB cell", ["fk", "--legs", str(f["legs_big_cell"]), "--out", out("c.csv")], bad),
        (
            "export-linuxcnc z_zero 5 m",
            ["export-linuxcnc", "--head", str(f["z_zero_5"]), "--out", out("z5")],
            bad,
        ),
        ("validate bad inertia", ["validate", "--urdf", str(f["bad_inertia"])], bad),
        # 10. big inputs: the row cap, and the largest input it accepts within 2 GiB
        ("check rows over", ["check", "--legs", str(f["legs_over"]), "--out", out("o.csv")], bad),
        ("check rows at cap", ["check", "--legs", str(f["legs_max"]), "--out", out("m.csv")], {0}),
        # 10. arguments checked before any work
        ("nc step -1", ["nc", helix, "--step-mm", "-1"], bad),
        # 11. design sweeps
        *(
            (
                f"design --scheduler {a!r}",
                ["design", good, "--out", out("s"), "--scheduler", a],
                bad,
            )
            for a in ("garbage", "tcp://[::1", "inproc://nothing", "", "tcp://host:99999")
        ),
        ("design base head FIFO", ["design", str(f["fifo_base_spec"]), "--out", out("f")], bad),
        ("design base /dev/zero", ["design", str(f["zero_base_spec"]), "--out", out("z")], bad),
        *(
            (f"design {k}", ["design", good, "--out", str(f[k]), "--resume", "--workers", "1"], bad)
            for k in ("resume_latin1", "resume_nul", "resume_fifo")
        ),
        ("design over results", ["design", good, "--out", str(f["existing"])], bad),
        ("no command", [], bad),
        # 12. calibration and heads as built (the arguments' cases run in-process in
        # tests/test_calibration.py; here the files that must be read under the limits)
        *(
            (f"calibrate {k}", ["calibrate", str(f[k]), "--out", out("c.toml")], bad)
            for k in ("binary", "fifo", "meas_mm_as_m")
        ),
        ("ik head joints_deep", ["ik", "--head", str(f["joints_deep"]), *POSE], bad),
        (
            "check a head as built",
            ["check", "--head", str(f["joints_ok"]), "--q", "0.6269", "0.8121", "0.8123"],
            verdict,
        ),
    ]


def _run(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "powerhead.app.cli", *argv],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=SECONDS,
            preexec_fn=_limits,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        return -1, "", f"timed out after {SECONDS} s"
    return proc.returncode, proc.stdout, proc.stderr


def test_every_command_on_bad_input(tmp_path: Path) -> None:
    files = _files(tmp_path)
    cases = _cases(files, tmp_path)
    # A busy port: something else holds it.
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    busy = sock.getsockname()[1]
    cases.append(
        ("view on a busy port", ["view", *POSE, "--port", str(busy), "--seconds", "1"], {2})
    )
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda c: _run(c[1], tmp_path), cases))
    sock.close()
    failures = []
    for (name, _argv, allowed), (code, _, err) in zip(cases, results, strict=True):
        lines = [ln for ln in err.splitlines() if ln.strip()]
        problem = None
        if "Traceback" in err:
            problem = "traceback: " + lines[-1]
        elif code not in allowed:
            problem = f"exit {code}, expected {sorted(allowed)}: {lines[-1:]}"
        elif code == 2 and len(lines) != 1:
            problem = f"{len(lines)} lines on stderr: {lines[:3]}"
        if problem:
            failures.append(f"{name}: {problem}")
    assert not failures, "\n".join(failures)
    # The data errors of a replay are FAULTs, and its summary is written.
    summary = json.loads((tmp_path / "out" / "rph" / "summary.json").read_text())
    assert summary["counts"]["FAULT"] >= 1 and summary["samples"] == 3
    # A batch FK marks the row it cannot solve and finishes.
    fk = (tmp_path / "out" / "fk.csv").read_text().splitlines()
    assert len(fk) == 4 and fk[0].endswith("reason") and ",0," in fk[2]
