"""A teaching session driven through the real page: `sgxcs teach` in a subprocess, headless
Chromium (Selenium) acting as the person, who gives the paper's signals (points at the target
once a problem, nods when the robot gazes at it, else shakes) by clicks and keys.

    python benchmarks/teach_through_page.py --seconds 120 --out results/teach_page \\
        [--screenshot docs/teach.png]

Prints what the session did (problems, tests solved, problems to convergence, signals given) and
checks two things: the folder replays to the same trials (`sgxcs run OUT/replay.toml`), and, as
this person is the paper's teacher in every learning step, the trials equal those of the
simulated teacher (`sgxcs run` of the page's default config) for the same number of problems.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import WebDriverWait

from experiments.teach import DEFAULT_CONFIG

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from experiments.run.metrics import convergence_problem  # noqa: E402
from experiments.run.trials import read_trials  # noqa: E402


def chromium(width: int = 1400, height: int = 1420) -> webdriver.Chrome:
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}", "--hide-scrollbars"):  # fmt: skip
        options.add_argument(arg)
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)


def data(d) -> dict:
    return d.execute_script("return Object.assign({}, document.body.dataset)")


def until(d, predicate, timeout: float = 30.0) -> dict:
    def shown(d):
        x = data(d)
        return x if predicate(x) else False

    return WebDriverWait(d, timeout, poll_frequency=0.01).until(shown)


def teach(d, seconds: float, screenshot: Path | None) -> dict:
    """Act as the person until the session ends or ``seconds`` pass; then press End."""
    body = d.find_element(By.TAG_NAME, "body")
    start = time.monotonic()
    counts = {"steps": 0, "clicks": 0, "keys": 0}
    shot_at = start + 0.8 * seconds
    while True:
        x = until(d, lambda x: x.get("call") or x.get("status") == "ended")
        if x["status"] == "ended":
            break
        if time.monotonic() - start > seconds:
            d.find_element(By.ID, "btn-end").click()
            until(d, lambda x: x.get("status") == "ended")
            break
        call, target, gaze = x["call"], x["target"], x["gaze"]
        by_keys = counts["steps"] % 2 == 1
        if x["pointing"] != target:
            if by_keys:
                body.send_keys(target)
            else:
                d.find_element(By.CSS_SELECTOR, f'#table g.button[data-button="{target}"]').click()
            until(d, lambda x, t=target: x.get("pointing") == t)
        if screenshot is not None and time.monotonic() > shot_at:  # pointed, not yet nodded
            d.save_screenshot(str(screenshot))
            screenshot = None
        nod = gaze == target
        if by_keys:
            body.send_keys("n" if nod else Keys.ARROW_LEFT)
            counts["keys"] += 1
        else:
            d.find_element(By.ID, "btn-nod" if nod else "btn-shake").click()
            counts["clicks"] += 1
        counts["steps"] += 1
        until(d, lambda x, c=call: x.get("call") != c)
    counts["seconds"] = round(time.monotonic() - start, 1)
    return counts


def run_cli(*args: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "experiments", *args, "--json"], cwd=ROOT,
                         check=True, capture_output=True, text=True)  # fmt: skip
    return json.loads(out.stdout)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=120.0, help="how long the person teaches")
    p.add_argument("--out", type=Path, default=Path("results/teach_page"))
    p.add_argument("--screenshot", type=Path, default=None)
    args = p.parse_args()
    if args.out.exists():
        shutil.rmtree(args.out)
    server = subprocess.Popen(
        [sys.executable, "-m", "experiments", "teach", "--out", str(args.out), "--no-browser",
         "--delay", "30", "--json"],
        cwd=ROOT, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    url = re.search(r"http://\S+", server.stdout.readline()).group(0)
    d = chromium()
    try:
        d.get(url)
        person = teach(d, args.seconds, args.screenshot)
    finally:
        d.quit()
    rest = server.stdout.read()
    server.wait(30)
    summary = json.loads(rest[rest.index("{") :])
    trials = read_trials(args.out / "trials.csv")
    n = len(trials)
    with tempfile.TemporaryDirectory() as tmp:
        run_cli("run", str(args.out / "replay.toml"), "--out", f"{tmp}/replay", "--quiet")
        same_replay = (Path(tmp) / "replay/trials.csv").read_bytes() == (
            args.out / "trials.csv"
        ).read_bytes()
        run_cli("run", DEFAULT_CONFIG, "--set", f"run.problems={n}", "--out", f"{tmp}/paper",
                "--quiet")  # fmt: skip
        same_paper = (Path(tmp) / "paper/trials.csv").read_bytes() == (
            args.out / "trials.csv"
        ).read_bytes()
    tests = [t for t in trials if t["mode"] == "exploit"]
    last = tests[-50:]
    report = {
        "person": person,
        "problems": n,
        "learning_problems": n - len(tests),
        "tests_solved": sum(t["reward"] > 0 for t in tests),
        "tests_optimal": sum(int(t["optimal"]) for t in tests),
        "optimal_fraction_last_50_tests": round(sum(int(t["optimal"]) for t in last) / len(last), 3)
        if last
        else None,
        "mean_steps_last_50_tests": round(sum(t["steps"] for t in last) / len(last), 2)
        if last
        else None,
        "problems_to_convergence": {w: convergence_problem(trials, w) for w in (500, 100, 50, 20)},
        "signals_in_the_trials": int(trials[-1]["signals"]) if trials else 0,
        "signals_all": summary["signals"],
        "steps_per_s": round(person["steps"] / person["seconds"], 2),
        "replay_gives_the_same_trials": same_replay,
        "same_trials_as_the_simulated_paper_teacher": same_paper,
    }
    print(json.dumps(report, indent=2))
    return 0 if same_replay else 1


if __name__ == "__main__":
    sys.exit(main())
