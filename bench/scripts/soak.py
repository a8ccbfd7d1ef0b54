"""The soak (issue 26 item 5): 16 agents in realtime at 100 Hz for an hour, a fault every
minute from the campaign's kinds, and every process's resident memory sampled once a minute.
Not part of CI: it takes as long as it runs.

usage: python3 bench/scripts/soak.py [--minutes 60] [--agents 16] [--bin-dir target/release]
                                     [--out DIR]

Writes DIR/soak.toml (the run's config), DIR/run/ (what `enclose run` writes), DIR/rss.csv
(minute, role, pid, rss_kib) and DIR/soak.md (each role's RSS at the first full minute, the
middle and the end, its largest value and its growth over the second half, the run's exit
code, verdict and which ticks report.json covers). A role is `world`, `monitor`,
`router`, `injector` or `agent-K`; a restarted process is the same role under a new pid.
Exit 0 when the run ended (any verdict) with a report of every tick (a monitor-crash's
successor recovers only the world's last `[monitor] recovery_ticks` states, 10 s by default,
and declares the ticks before them lost in report.json `takeover`) and no role grew by more
than 10 % over the second half, else 1. The monitor keeps per-tick series for its report, so it
grows with the run (about 0.3 MB a minute at 100 Hz, 16 agents); every other role is flat.
"""

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

# One fault a minute, in this order, over and over: every kind a realtime run can take.
FAULTS = [
    'kind = "drop"\nstart = {t}\nduration = 2.0\nprobability = 0.3',
    'kind = "delay"\nstart = {t}\nduration = 2.0\ndelay = 3\njitter = 3',
    'kind = "duplicate"\nstart = {t}\nduration = 2.0\nprobability = 0.5',
    'kind = "reorder"\nstart = {t}\nduration = 2.0\nprobability = 0.3',
    'kind = "noise-burst"\nstart = {t}\nduration = 2.0\nnoise_std = 0.02',
    'kind = "outlier"\nstart = {t}\nduration = 2.0\nprobability = 0.1\nmagnitude = 0.5',
    'kind = "crash"\nstart = {t}\nrestart_after = 1.0\nagents = [{k}]',
    'kind = "pause"\nstart = {t}\nduration = 0.5\nagents = [{k}]',
    'kind = "freeze"\nstart = {t}\nduration = 1.0\nagents = [{k}]',
    'kind = "monitor-crash"\nstart = {t}\nrestart_after = 0.5',
    'kind = "router-restart"\nstart = {t}\nduration = 0.5',
    'kind = "garbage"\nstart = {t}\nduration = 2.0\ncount = 10',
    'kind = "target-jump"\nstart = {t}\noffset = [0.5, 0.25]',
]


def config(minutes: int, agents: int) -> str:
    """A ring of `agents` around a moving target, realtime at 100 Hz for `minutes`."""
    ring = [(2.0 * math.cos(2 * math.pi * i / agents), 2.0 * math.sin(2 * math.pi * i / agents))
            for i in range(agents)]
    # A fixed perturbation of the ring (no randomness: two soaks start alike).
    start = [(x + 0.3 * math.sin(3.1 * i), y + 0.3 * math.cos(1.7 * i))
             for i, (x, y) in enumerate(ring)]
    points = lambda ps: "[" + ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in ps) + "]"
    faults = []
    for m in range(1, minutes):
        text = FAULTS[(m - 1) % len(FAULTS)].format(t=60.0 * m + 20.0, k=m % agents)
        faults.append("[[faults]]\n" + text)
    return f"""name = "soak"
[swarm]
law = "fixed"
gain = 1.0
pattern = {points(ring)}
initial = {points(start)}
[target]
motion = "sinusoid"
start = [0.0, 0.0]
velocity = [0.0, 0.0]
amplitude = [0.5, 0.3]
omega = [0.2, 0.3]
phase = [0.0, 0.0]
[sensing]
frames = "random"
seed = 1
[clock]
mode = "realtime"
dt = 0.01
steps = {minutes * 6000}
[monitor]
record = "truth"
""" + "\n".join(faults) + "\n"


def role(cmdline: list) -> str:
    """The role of one of the run's processes, from its command line."""
    exe = os.path.basename(cmdline[0])
    if exe == "enclose-agent":
        return "agent-" + cmdline[cmdline.index("--id") + 1]
    if exe in ("enclose-world", "enclose-monitor"):
        return exe.removeprefix("enclose-")
    if exe == "enclose" and len(cmdline) > 1 and cmdline[1] in ("router", "inject"):
        return {"router": "router", "inject": "injector"}[cmdline[1]]
    return ""


def sample(launcher: int) -> list:
    """(role, pid, rss in KiB) of every live process `enclose run` started (its children)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        if fields.get("PPid", "").strip() != str(launcher):
            continue
        r = role([a.decode(errors="replace") for a in cmdline if a])
        rss = fields.get("VmRSS", "").split()
        if r and rss:
            found.append((r, int(entry), int(rss[0])))
    return found


def summary(rows: list, minutes: int) -> dict:
    """Per role: RSS at the first full minute, the middle, the end; the largest; the growth
    over the second half (end / middle - 1)."""
    by_role = {}
    for minute, r, _, rss in rows:
        by_role.setdefault(r, {}).setdefault(minute, 0)
        by_role[r][minute] += rss
    out = {}
    for r, series in sorted(by_role.items()):
        ms = sorted(series)
        first = series[ms[0]]
        middle = series[min(ms, key=lambda m: abs(m - minutes / 2))]
        last = series[ms[-1]]
        out[r] = dict(first=first, middle=middle, last=last, max=max(series.values()),
                      growth=last / middle - 1.0 if middle else float("nan"))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=int, default=60)
    p.add_argument("--agents", type=int, default=16)
    p.add_argument("--bin-dir", default="target/release")
    p.add_argument("--out", default=f"target/soak-{time.strftime('%Y%m%d-%H%M%S')}")
    a = p.parse_args()
    if a.minutes < 2:
        p.error("--minutes must be at least 2 (one fault a minute from the second)")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = out / "soak.toml"
    cfg.write_text(config(a.minutes, a.agents))
    enclose = str(Path(a.bin_dir) / "enclose")
    checked = subprocess.run([enclose, "check", str(cfg)], capture_output=True, text=True)
    if checked.returncode != 0:
        print(f"soak: the generated config does not validate:\n{checked.stderr}", file=sys.stderr)
        return 1
    swarm = f"soak{os.getpid()}"
    launcher = subprocess.Popen(
        [enclose, "run", str(cfg), "--out", str(out / "run"), "--swarm", swarm, "--quiet"],
        stdout=open(out / "launcher.log", "w"), stderr=subprocess.STDOUT)
    rows = []
    started = time.monotonic()
    minute = 1
    try:
        while launcher.poll() is None:
            time.sleep(max(0.0, started + 60.0 * minute - time.monotonic()))
            if launcher.poll() is not None:
                break
            for r, pid, rss in sample(launcher.pid):
                rows.append((minute, r, pid, rss))
            total = sum(rss for m, _, _, rss in rows if m == minute)
            print(f"soak: minute {minute}/{a.minutes}: {total / 1024:.0f} MiB in "
                  f"{sum(1 for m, *_ in rows if m == minute)} processes", flush=True)
            minute += 1
    except KeyboardInterrupt:
        launcher.send_signal(signal.SIGINT)
    code = launcher.wait()
    with open(out / "rss.csv", "w") as f:
        f.write("minute,role,pid,rss_kib\n")
        f.writelines(f"{m},{r},{pid},{rss}\n" for m, r, pid, rss in rows)
    report_path = out / "run" / "report.json"
    report = json.loads(report_path.read_text()) if report_path.exists() else {}
    stats = summary(rows, a.minutes)
    worst = max((s["growth"] for s in stats.values() if not math.isnan(s["growth"])), default=0.0)
    steps = a.minutes * 6000
    first = report.get("summary", {}).get("first_tick")
    covered = "no report" if first is None else f"ticks {first}..{steps} of 0..{steps}"
    lost = (report.get("takeover") or {}).get("lost")
    if lost:
        covered += f" (ticks {lost['first']}..{lost['last']} lost: the last monitor-crash's outage outlasted the world's recent states)"
    lines = [
        f"# Soak: {a.agents} agents, realtime 100 Hz, {a.minutes} min, a fault a minute",
        "",
        f"`enclose run` exit {code}; verdict {report.get('verdict', 'none')}; "
        f"report.json covers {covered}; "
        f"{len(rows)} samples.",
        "",
        "| role | RSS minute 1 (KiB) | middle | end | max | growth over the second half |",
        "|---|---|---|---|---|---|",
    ] + [f"| {r} | {s['first']} | {s['middle']} | {s['last']} | {s['max']} | {100 * s['growth']:+.1f} % |"
         for r, s in stats.items()]
    (out / "soak.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    ok = report.get("complete") is True and first == 0 and worst <= 0.10
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
