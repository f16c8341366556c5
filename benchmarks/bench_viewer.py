"""Benchmark of seeing runs: replay page size, load time and frame rate in headless Chromium, and
the time to export a video.

    /work/venv/bin/python benchmarks/bench_viewer.py [--repeats 3] [--skip-video]

Scenarios: the paper's (MMDF, 3 robots, 256 targets, 15 m arena, 3600 s) and a swarm (1,000 robots,
100,000 targets, 300 m arena, 600 s). Goals: the paper page at most 5 MB and its first frame drawn
in under 2 s; a 60-minute run exported at 30x in under 60 s. Every figure is a median of
``--repeats`` measurements.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import forage
from forage.video import animate
from forage.viewer import write_replay
from results_file import save

CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 1400, "height": 900}
FPS_WINDOW_S = 3.0
SCENARIOS = {
    "paper (MMDF, 3 robots, 1 h)": {"algorithm": "mmdf", "seed": 1},
    "swarm (1,000 robots, 10 min)": {
        "robots": 1000,
        "targets": 100_000,
        "arena_size": 300,
        "duration": 600,
    },
}


def folder_size(folder: Path) -> int:
    return sum(path.stat().st_size for path in folder.iterdir() if path.suffix != ".html")


def measure_page(browser, page_path: Path, repeats: int) -> tuple[float, float]:
    """Median first-frame time (s after navigation start) and median frames per second while
    playing at 10x."""
    loads, rates = [], []
    for _ in range(repeats):
        page = browser.new_page(viewport=VIEWPORT)
        page.goto(page_path.as_uri())
        page.wait_for_function("window.forageReplay && forageReplay.firstFrameMs() !== null")
        loads.append(page.evaluate("forageReplay.firstFrameMs()") / 1000)
        page.evaluate("forageReplay.setTime(60); forageReplay.setSpeed(10); forageReplay.play()")
        page.wait_for_timeout(500)  # let the first full redraws pass
        frames = page.evaluate("forageReplay.frameCount()")
        started = time.perf_counter()
        page.wait_for_timeout(FPS_WINDOW_S * 1000)
        rates.append(
            (page.evaluate("forageReplay.frameCount()") - frames) / (time.perf_counter() - started)
        )
        page.close()
    return statistics.median(loads), statistics.median(rates)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="measurements per figure (median)")
    parser.add_argument("--skip-video", action="store_true", help="no video export timing")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    rows = []
    with tempfile.TemporaryDirectory() as scratch, sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS
        )
        for name, overrides in SCENARIOS.items():
            started = time.perf_counter()
            result = forage.simulate(**overrides)
            simulated = time.perf_counter() - started
            folder = result.save(Path(scratch) / f"run{len(rows)}")
            started = time.perf_counter()
            page = write_replay(result, folder / "replay.html")
            written = time.perf_counter() - started
            load, rate = measure_page(browser, page, args.repeats)
            rows.append(
                (name, simulated, folder_size(folder), page.stat().st_size, written, load, rate)
            )
            print(f"measured {name}", file=sys.stderr)
        browser.close()

        print(
            f"\nreplay page (medians of {args.repeats}; headless Chromium, software rendering; "
            "the first simulation includes the engine's compile when its cache is cold)"
        )
        print(
            f"{'scenario':30} {'simulate s':>10} {'result MB':>10} {'HTML MB':>8} "
            f"{'write s':>8} {'load s':>7} {'play fps':>9}"
        )
        for name, simulated, result_bytes, html_bytes, written, load, rate in rows:
            print(
                f"{name:30} {simulated:10.1f} {result_bytes / 1e6:10.2f} {html_bytes / 1e6:8.2f} "
                f"{written:8.2f} {load:7.2f} {rate:9.1f}"
            )
        report: dict = {
            "replay": {
                name: {
                    "simulate_s": simulated,
                    "result_mb": result_bytes / 1e6,
                    "html_mb": html_bytes / 1e6,
                    "write_s": written,
                    "load_s": load,
                    "play_fps": rate,
                }
                for name, simulated, result_bytes, html_bytes, written, load, rate in rows
            }
        }

        if not args.skip_video:
            result = forage.simulate(algorithm="mmdf", seed=1)
            times = []
            for repeat in range(args.repeats):
                started = time.perf_counter()
                path = animate(result, Path(scratch) / f"paper{repeat}.mp4", speed=30, quiet=True)
                times.append(time.perf_counter() - started)
            print(
                "\nvideo export: paper run (MMDF, 3600 s) at 30x, 30 fps, 1280 x 720 MP4 "
                f"(3601 frames): median {statistics.median(times):.1f} s "
                f"(runs: {', '.join(f'{t:.1f}' for t in times)}), "
                f"{path.stat().st_size / 1e6:.1f} MB"
            )
            report["video_paper_30x"] = {
                "median_s": statistics.median(times),
                "runs_s": times,
                "mp4_mb": path.stat().st_size / 1e6,
            }
    save("viewer", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
