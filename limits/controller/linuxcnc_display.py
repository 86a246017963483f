#!/usr/bin/python3
"""headless.py: a display program without a screen for the exported LinuxCNC machine.

``export-linuxcnc`` copies this file into its folder as ``headless.py``; the INI
``powerhead_headless.ini`` names it as its ``[DISPLAY] DISPLAY``, and the ``linuxcnc`` script
starts it as ``headless.py -ini INI``. It imports nothing of powerhead: it runs under Debian's
``/usr/bin/python3``, which has LinuxCNC's Python modules ``linuxcnc`` and ``hal``.

It takes the machine out of E-stop, switches it on, loads the INI's ``[HAL] POSTGUI_HALFILE``
(as AXIS does), then runs commands, one per line, from the file named by the environment
variable ``POWERHEAD_SCRIPT`` (else from standard input), and writes one JSON object per command
to the file named by ``POWERHEAD_OUTPUT`` (else to standard output). When the commands end, it
exits, and LinuxCNC shuts the machine down. Commands (a line starting with ``#`` is a
comment):

- ``home``: home every joint;
- ``mdi LINE``: run one MDI block and wait until the machine stands still;
- ``program FILE``: run a G-code program to its end (or to the error that stops it);
- ``jog AXIS SPEED DISTANCE``: a world (teleop) jog of AXIS (X Y Z A B) by DISTANCE (mm or
  deg; negative: the other way) at SPEED (per minute);
- ``on``: E-stop reset and machine on again (after a stop that switched motion off);
- ``show PIN ...``: the pins' values (``{comp}`` in a name stands for the component's prefix);
- ``wait SECONDS``; ``record FILE``: from now on, the servo period's samples of the legs,
  the table, the world axes and the guard go to FILE (CSV, written when the commands end).

Each result holds: the command, ``ok`` (no error, no stop by the guard, and the machine still
on), the errors and messages LinuxCNC reported, how many stops the guard requested, the joints
(mm) and the world position (mm, deg), the guard's state and reason, and the line of the
program that motion was on.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from typing import Any

#: The signals the recorder samples each servo period (sampler's types: f float, s s32, b bit).
RECORD = (
    ("q1", "f", "joint.2.pos-fb"),
    ("q2", "f", "joint.3.pos-fb"),
    ("q3", "f", "joint.4.pos-fb"),
    ("tx", "f", "joint.0.pos-fb"),
    ("ty", "f", "joint.1.pos-fb"),
    ("X", "f", "axis.x.pos-cmd"),
    ("Y", "f", "axis.y.pos-cmd"),
    ("Z", "f", "axis.z.pos-cmd"),
    ("A", "f", "axis.a.pos-cmd"),
    ("B", "f", "axis.b.pos-cmd"),
    ("tool", "f", "motion.tooloffset.z"),
    ("state", "s", "{comp}.0.guard-state"),
    ("stop", "b", "{comp}.0.guard-stop"),
    ("brake_mm", "f", "{comp}.0.guard-brake-mm"),
    ("enabled", "b", "motion.motion-enabled"),
    ("line", "s", "motion.program-line"),
)
AXES = "XYZAB"


def main() -> int:
    import hal  # type: ignore[import-not-found]
    import linuxcnc  # type: ignore[import-not-found]

    ini_path = sys.argv[sys.argv.index("-ini") + 1] if "-ini" in sys.argv else "powerhead.ini"
    ini = linuxcnc.ini(ini_path)
    comp = (ini.find("KINS", "KINEMATICS") or "powerhead_kins").replace("_", "-")
    stat, cmd, err = linuxcnc.stat(), linuxcnc.command(), linuxcnc.error_channel()
    me = hal.component("powerhead-headless")  # hal.get_value needs a component of its own
    me.ready()
    out_path = os.environ.get("POWERHEAD_OUTPUT")
    out = open(out_path, "w", encoding="utf-8") if out_path else sys.stdout
    script = os.environ.get("POWERHEAD_SCRIPT")
    lines = open(script, encoding="utf-8").read().splitlines() if script else sys.stdin
    recorder: dict[str, Any] = {}
    messages: list[str] = []

    def drain() -> None:
        while True:
            m = err.poll()
            if not m:
                return
            messages.append(str(m[1]).strip())

    def wait(cond: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            stat.poll()
            drain()
            if cond():
                return True
            time.sleep(0.005)
        return False

    def idle() -> bool:
        return (
            stat.interp_state == linuxcnc.INTERP_IDLE
            and stat.queue == 0
            and stat.inpos
            and not any(j["velocity"] for j in stat.joint[:5])
        )

    def pin(name: str) -> Any:
        try:
            return hal.get_value(name.format(comp=comp))
        except Exception:
            return None

    stops = [pin("{comp}.0.guard-stops") or 0]

    def report(command: str, ok: bool, **extra: Any) -> None:
        time.sleep(0.05)
        stat.poll()
        drain()
        state = pin("{comp}.0.guard-state")
        now = pin("{comp}.0.guard-stops") or 0
        stopped, stops[0] = now - stops[0], now
        row = {
            "command": command,
            "ok": ok and not stopped and stat.task_state == linuxcnc.STATE_ON,
            "errors": list(messages),
            "guard_stops": stopped,
            "joints": list(stat.joint_actual_position[:5]),
            "world": list(stat.actual_position[:5]),
            "guard_state": state,
            "guard_reason": pin("{comp}.0.guard-reason"),
            "enabled": stat.task_state == linuxcnc.STATE_ON,
            "motion_line": stat.motion_line,
            **extra,
        }
        messages.clear()
        out.write(json.dumps(row) + "\n")
        out.flush()

    def mode(m: int) -> None:
        if stat.task_mode != m:
            cmd.mode(m)
            wait(lambda: stat.task_mode == m, 5.0)

    def switch_on() -> bool:
        cmd.state(linuxcnc.STATE_ESTOP_RESET)
        cmd.state(linuxcnc.STATE_ON)
        return wait(lambda: stat.task_state == linuxcnc.STATE_ON, 10.0)

    def start_recording(path: str) -> None:
        cfg = "".join(kind for _, kind, _ in RECORD)
        halcmd = ["halcmd"]
        subprocess.run([*halcmd, "loadrt", "sampler", f"cfg={cfg}", "depth=20000"], check=True)
        for k, (_, _, source) in enumerate(RECORD):
            name = source.format(comp=comp)
            shown = subprocess.run(
                [*halcmd, "-s", "show", "pin", name], capture_output=True, text=True, check=True
            ).stdout.split()
            # A pin already on a signal: the sampler joins it; else a new signal.
            linked = [shown[i + 1] for i, w in enumerate(shown[:-1]) if w in ("==>", "<==")]
            signal = linked[0] if linked else f"powerhead-rec-{k}"
            pins = [f"sampler.0.pin.{k}"] if linked else [name, f"sampler.0.pin.{k}"]
            subprocess.run([*halcmd, "net", signal, *pins], check=True)
        subprocess.run([*halcmd, "addf", "sampler.0", "servo-thread"], check=True)
        sink = open(path + ".raw", "w", encoding="utf-8")
        proc = subprocess.Popen(["halsampler", "-c", "0", "-t"], stdout=sink)
        recorder.update(path=path, sink=sink, proc=proc)

    def stop_recording() -> None:
        if not recorder:
            return
        time.sleep(0.2)
        recorder["proc"].terminate()
        recorder["proc"].wait(10)
        recorder["sink"].close()
        raw = recorder["path"] + ".raw"
        with (
            open(raw, encoding="utf-8") as src,
            open(recorder["path"], "w", encoding="utf-8") as dst,
        ):
            dst.write("sample," + ",".join(name for name, _, _ in RECORD) + "\n")
            for line in src:
                parts = line.split()
                if len(parts) == len(RECORD) + 1:
                    dst.write(",".join(parts) + "\n")
        os.unlink(raw)
        recorder.clear()

    switch_on()
    postgui = ini.find("HAL", "POSTGUI_HALFILE")
    if postgui:
        subprocess.run(["halcmd", "-i", ini_path, "-f", postgui], check=True)
    for raw_line in lines:
        line = raw_line.strip()
        if not line or line.startswith("#"):
            continue
        verb, _, rest = line.partition(" ")
        rest = rest.strip()
        if verb == "home":
            mode(linuxcnc.MODE_MANUAL)
            cmd.home(-1)
            ok = wait(lambda: all(stat.homed[:5]), 30.0)
            if ok:
                cmd.teleop_enable(1)
            report(line, ok)
        elif verb == "mdi":
            mode(linuxcnc.MODE_MDI)
            cmd.mdi(rest)
            wait(lambda: stat.interp_state != linuxcnc.INTERP_IDLE or not idle(), 0.5)
            ok = wait(idle, 600.0)
            report(line, ok and not messages)
        elif verb == "program":
            mode(linuxcnc.MODE_AUTO)
            cmd.program_open(os.path.abspath(rest))
            cmd.auto(linuxcnc.AUTO_RUN, 0)
            wait(lambda: stat.interp_state != linuxcnc.INTERP_IDLE, 2.0)
            ok = wait(idle, 600.0)
            report(line, ok and not messages)
        elif verb == "jog":
            axis, speed, distance = rest.split()
            mode(linuxcnc.MODE_MANUAL)
            cmd.teleop_enable(1)
            wait(lambda: stat.motion_mode == linuxcnc.TRAJ_MODE_TELEOP, 2.0)
            k = AXES.index(axis.upper())
            cmd.jog(linuxcnc.JOG_INCREMENT, False, k, float(speed) / 60.0, float(distance))
            wait(lambda: not idle(), 0.5)
            ok = wait(idle, 600.0)
            report(line, ok and not messages)
        elif verb == "on":
            report(line, switch_on())
        elif verb == "show":
            report(line, True, pins={name: pin(name) for name in rest.split()})
        elif verb == "wait":
            time.sleep(float(rest))
            report(line, True)
        elif verb == "record":
            start_recording(os.path.abspath(rest))
            report(line, True)
        else:
            messages.append(
                f"unknown command {verb!r}: home, mdi, program, jog, on, show, wait, record"
            )
            report(line, False)
    stop_recording()
    if out is not sys.stdout:
        out.close()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:  # the machine stops when the display exits: say why first
        print(f"headless.py: {type(exc).__name__}: {exc}", file=sys.stderr)
        if os.environ.get("POWERHEAD_OUTPUT"):
            with open(os.environ["POWERHEAD_OUTPUT"], "a", encoding="utf-8") as f:
                f.write(json.dumps({"command": None, "ok": False, "errors": [repr(exc)]}) + "\n")
        sys.exit(1)
