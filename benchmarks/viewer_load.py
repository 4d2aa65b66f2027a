"""How long a recording takes to load in the real Rerun web viewer, headless.

Serves an ``.rrd`` file with the ``rerun`` binary of the active environment
(``rerun FILE --serve-web``), opens it in headless Chromium through playwright with a
software WebGL renderer, and takes a screenshot every ``--every`` seconds. The
recording counts as loaded when the screenshots stay the same, pixel for pixel, for
``--settle`` seconds (the viewer draws nothing new once every chunk has arrived and
every view has drawn it; while loading on an idle machine it pauses for up to ~5 s);
the time reported is that of the first of those shots, from the moment the page was
opened. The shots are kept in ``--out`` so that "loaded" can be checked by eye, and
the server's log in ``OUT/server.log``. The viewer can show the recording's name and
no data, an empty page, for over 30 s before the data comes (on 2 cores, in 3 of 9
runs idle and 5 of 6 at load average 7, before this script waited them out): a page
whose middle is one colour (:func:`is_blank`) does not count as settled.

Usage::

    python benchmarks/viewer_load.py results/comparison.rrd --out out/load
    python benchmarks/viewer_load.py R/comparison.rrd --json load.json
    python benchmarks/viewer_load.py F/comparison.rrd --out out/F_tabs --click 63,50 --click 484,50

Needs Debian's ``chromium`` (``apt-get install -y chromium``) and ``pip install
playwright`` (no ``playwright install``: the system Chromium is used). The steps of
serving and opening are those of the workplace's ``shared/tools/viewer_shots.py``
(copied here, not imported: the project never reads ``shared/``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import cv2
from machine import machine_info, package_versions, write_json


def free_port() -> int:
    """A TCP port free on the loopback interface now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_ports(ports: list[int], timeout_s: float = 30.0) -> None:
    """Return once every port of ``ports`` accepts a TCP connection on loopback."""
    deadline = time.monotonic() + timeout_s
    for port in ports:
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise SystemExit(f"the rerun server did not open port {port}") from None
                time.sleep(0.2)


def is_blank(png: Path) -> bool:
    """Whether the middle of the page (the viewport, between the panels) is one colour:
    the viewer's empty page, with the recording's name and no data yet, which can stay
    unchanged past any settle time. A loaded recording draws its views there."""
    image = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    if image is None:
        return True
    h, w = image.shape
    middle = image[int(0.15 * h) : int(0.7 * h), int(0.25 * w) : int(0.75 * w)]
    return float(middle.std()) < 1.0


def shoot_until_settled(
    page, out: Path, prefix: str, every_s: float, settle_s: float, timeout_s: float
) -> tuple[float | None, float | None, list[dict]]:
    """Screenshot ``page`` every ``every_s`` s into ``out/{prefix}-NNN.png`` until the
    shots stay the same for ``settle_s`` s, with the views drawn (not :func:`is_blank`),
    or ``timeout_s`` s have passed.

    Returns ``(settled_s, first_changed_s, shots)``: the time (s from the call) of the
    first of the equal shots, or None if they never settled; the time of the first
    shot that differs from the first one, or None; and every shot's time, file and
    digest.
    """
    shots: list[dict] = []
    settled = first_changed = None
    same_since: float | None = None
    t0 = time.monotonic()
    while (t := time.monotonic() - t0) < timeout_s:
        path = out / f"{prefix}-{len(shots):03d}.png"
        page.screenshot(path=path)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        shots.append({"t_s": round(t, 1), "file": path.name, "sha256": digest})
        print(f"{t:7.1f} s  {path.name}  {digest}", flush=True)
        if len(shots) > 1 and first_changed is None and digest != shots[0]["sha256"]:
            first_changed = round(t, 1)
        same = len(shots) > 1 and digest == shots[-2]["sha256"]
        if same and first_changed is not None and not is_blank(path):
            same_since = shots[-2]["t_s"] if same_since is None else same_since
            if t - same_since >= settle_s:
                settled = same_since
                break
        else:
            same_since = None
        time.sleep(max(0.0, every_s - (time.monotonic() - t0 - t)))
    return settled, first_changed, shots


def measure(
    rrd: Path,
    out: Path,
    every_s: float,
    settle_s: float,
    timeout_s: float,
    size: tuple[int, int],
    clicks: list[tuple[int, int]] = (),
) -> dict:
    """Open ``rrd`` in the web viewer and time it until the shots stay the same for
    ``settle_s`` seconds; then click each of ``clicks`` (viewport px, e.g. a tab) in
    turn and shoot again until settled (``out/click-K-NNN.png``, the settled one also
    as ``out/click-K.png``).

    Returns ``{"loaded_s": float | None, "first_drawn_s": float | None, "shots": [...],
    "clicks": [...]}``: ``loaded_s`` is ``None`` when the shots never settled within
    ``timeout_s``; ``first_drawn_s`` is the time of the first shot that differs from
    the first one (the page before the viewer has drawn anything).
    """
    from playwright.sync_api import sync_playwright

    rerun = shutil.which("rerun")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if rerun is None or chromium is None:
        raise SystemExit("need the rerun binary (rerun-sdk) and Debian's chromium package")
    out.mkdir(parents=True, exist_ok=True)
    web, grpc = free_port(), free_port()
    server_log = (out / "server.log").open("w")  # What the server says, for a failed load.
    server = subprocess.Popen(
        [
            rerun,
            str(rrd),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web),
            "--port",
            str(grpc),
        ],
        stdout=subprocess.DEVNULL,
        stderr=server_log,
        start_new_session=True,
    )
    url = (
        f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
        "&renderer=webgl"
    )
    clicked: list[dict] = []
    try:
        wait_for_ports([web, grpc])
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=chromium,
                args=[
                    "--no-sandbox",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--ignore-gpu-blocklist",
                    "--enable-webgl",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                ],
            )
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(url)
            loaded, first_drawn, shots = shoot_until_settled(
                page, out, "shot", every_s, settle_s, timeout_s
            )
            before = shots[-1]["sha256"] if shots else None
            for k, (x, y) in enumerate(clicks if loaded is not None else ()):
                for _ in range(2):  # A click the busy viewer missed is clicked once more.
                    page.mouse.click(x, y)
                    settled, _, these = shoot_until_settled(
                        page, out, f"click-{k}", every_s, settle_s, timeout_s
                    )
                    if not these or these[-1]["sha256"] != before:
                        break
                before = these[-1]["sha256"] if these else before
                if these:
                    shutil.copyfile(out / these[-1]["file"], out / f"click-{k}.png")
                clicked.append({"at": [x, y], "settled_s": settled, "shots": these})
            browser.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the server and its viewer child
        server.wait(timeout=10)
        server_log.close()
    return {"loaded_s": loaded, "first_drawn_s": first_drawn, "shots": shots, "clicks": clicked}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path, help="the recording (.rrd)")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("out/viewer_load"),
        help="folder for the screenshots (default out/viewer_load)",
    )
    ap.add_argument("--every", type=float, default=2.0, help="seconds between shots (2)")
    ap.add_argument(
        "--settle",
        type=float,
        default=12.0,
        help="seconds of unchanged shots that count as loaded (default 12)",
    )
    ap.add_argument("--timeout", type=float, default=300.0, help="give up after (s, 300)")
    ap.add_argument("--size", default="1600x1000", help="viewport WxH (default 1600x1000)")
    ap.add_argument("--json", type=Path, help="also write the result here")
    ap.add_argument(
        "--click",
        action="append",
        default=[],
        metavar="X,Y",
        help="once loaded, click here (viewport px, e.g. a tab) and shoot until settled; "
        "repeatable, in turn",
    )
    a = ap.parse_args(argv)
    if not a.rrd.is_file():
        ap.error(f"no such recording: {a.rrd}")
    if a.every <= 0 or a.settle < a.every or a.timeout <= 0:
        ap.error("--every and --timeout must be > 0 and --settle at least --every")
    try:
        w, h = (int(x) for x in a.size.lower().split("x"))
        clicks = [tuple(int(v) for v in c.split(",")) for c in a.click]
    except ValueError:
        ap.error("--size is WxH and --click X,Y, in whole pixels")
    if any(len(c) != 2 for c in clicks):
        ap.error("--click is X,Y")
    load_before = os.getloadavg()
    result = measure(a.rrd, a.out, a.every, a.settle, a.timeout, (w, h), clicks)
    result.update(
        rrd=str(a.rrd),
        size_mb=round(a.rrd.stat().st_size / 1e6, 2),
        load_average_before=load_before,
        load_average_after=os.getloadavg(),
        machine=machine_info(packages=package_versions(["rerun-sdk", "playwright"])),
    )
    loaded = result["loaded_s"]
    print(
        f"{a.rrd} ({result['size_mb']} MB): first drawn {result['first_drawn_s']} s, "
        + (
            f"loaded (settled) at {loaded} s"
            if loaded is not None
            else f"not settled within {a.timeout:.0f} s"
        )
        + f"; load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}"
    )
    if a.json:
        write_json(a.json, result)
    return 0 if loaded is not None else 1


if __name__ == "__main__":
    sys.exit(main())
