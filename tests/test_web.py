"""The leaderboard page in a real browser: headless Chromium (Debian's ``chromium`` package).

The page reports what rendered into ``body[data-render]`` from a small inline script (the number
of plots, how many drew a non-empty box, how many marks, the ranking's rows, the script errors
caught). Chromium dumps the DOM after the page's load event; a screenshot is taken and checked
for drawn pixels. In CI (``CI`` set) a missing browser is a failure, never a skip: ``.ci/run``
installs it. Elsewhere the tests skip and say why and how to install it in pytest's warnings
summary, which ``make test`` prints.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import warnings
import zlib
from pathlib import Path

import pytest

from leaderboard import results
from leaderboard.cli import main

SMALL = Path(__file__).parent / "data" / "protocol-small.json"
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def browser() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    message = (
        "no headless browser found (looked for " + ", ".join(BROWSERS) + "): install "
        "Debian's chromium package (apt-get install chromium); .ci/run does"
    )
    if os.environ.get("CI"):
        pytest.fail(message)
    warnings.warn(f"tests/test_web.py skipped: {message}", UserWarning, stacklevel=2)
    pytest.skip(message)


def run_browser(*args: str, tmp: Path) -> subprocess.CompletedProcess:
    cmd = [
        browser(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--disable-extensions",
        f"--user-data-dir={tmp / 'profile'}",
        "--virtual-time-budget=5000",
        *args,
    ]
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=120, env={**os.environ, "HOME": str(tmp)}
    )


def png_pixels(path: Path) -> tuple[int, int, list[bytes]]:
    """(width, height, rows of RGB(A) bytes) of an 8-bit, non-interlaced PNG."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0 and ctype in (2, 6)
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return (
        width,
        height,
        [r[:] for r in rows]
        if bpp == 3
        else [bytes(v for j, v in enumerate(r) if j % 4 != 3) for r in rows],
    )


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """A leaderboard page with two entries: dslpid (bench, ranked) and a self-reported copy
    (unranked, in a table of its own).
    """
    root = tmp_path_factory.mktemp("web")
    assert main(["bench", "--protocol", str(SMALL), "--out", str(root), "--quiet"]) == 0
    doc = results.load(root / "results" / "dslpid.json")
    doc["agent"].update(name="slower", source="external", description="dslpid, 1 cm worse")
    for e in doc["episodes"]:
        e["final_position_m"][0] += 0.01
        e["radial_error_m"] = round(
            (e["final_position_m"][0] ** 2 + e["final_position_m"][1] ** 2) ** 0.5, 9
        )
    doc.pop("summaries")
    doc.pop("aggregate")
    doc.pop("leaderboard")
    sub = root / "slower.json"
    results.write(sub, doc)
    assert (
        main(["submit", str(sub), "--protocol", str(SMALL), "--leaderboard", str(root), "--quiet"])
        == 0
    )
    return root / "index.html"


def test_page_loads_without_errors_and_renders_in_chromium(page, tmp_path):
    """Fails if the page throws a script error in Chromium, if the ranking does not have one row
    per verified agent (the self-reported one is in its own table), if a plot draws an empty
    box, or if fewer marks than expected were drawn.
    """
    r = run_browser("--dump-dom", page.as_uri(), tmp=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r'data-render="([^"]*)"', r.stdout)
    assert m, "the page's render report is missing: its script did not run to the load event"
    report = json.loads(m.group(1).replace("&quot;", '"'))
    assert report["errors"] == []
    assert report["rows"] == 1
    table = re.search(r'<table id="self-reported">.*?</table>', r.stdout, re.S)
    assert table and table.group(0).count("<tr>") == 2  # the header and "slower"
    # legends, the error-vs-wind panel, the drift matrix, one landing panel per verified agent
    assert report["plots"] >= 4 and report["drawn"] == report["plots"]
    # the verified agent: 2 task means, 8 landing points, 2 winds matrix cells (no drift task in
    # the small protocol)
    assert report["marks"] == 2 + 8 + 2
    assert "Uncaught" not in r.stderr


def test_screenshot_shows_the_table_and_plots(page, tmp_path):
    """Fails if Chromium cannot screenshot the page, or the screenshot is blank (fewer than 1 %
    non-white pixels) or has none of the plots' colours.
    """
    shot = tmp_path / "leaderboard.png"
    r = run_browser("--window-size=1280,2000", f"--screenshot={shot}", page.as_uri(), tmp=tmp_path)
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    w, h, rows = png_pixels(shot)
    assert (w, h) == (1280, 2000)
    ink = blue = 0
    for row in rows[::4]:
        for i in range(0, len(row), 12):
            red, green, b = row[i], row[i + 1], row[i + 2]
            ink += (red, green, b) != (255, 255, 255)
            blue += b > 150 and red < 60  # the first agent's colour, #0072B2
    total = (h // 4) * (w // 4)
    assert ink > 0.01 * total
    assert blue > 20
    keep = os.environ.get("CRAZYLAND_SCREENSHOT")
    if keep:
        shutil.copy(shot, keep)


def test_a_missing_browser_says_why_and_how_to_install_it(monkeypatch):
    """Fails if, without Chromium, the web tests skip silently (no warning in pytest's summary
    naming `apt-get install chromium`), or skip instead of failing in CI.
    """
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    monkeypatch.delenv("CI", raising=False)
    with pytest.warns(UserWarning, match=r"skipped: .*apt-get install chromium"):
        with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
            browser()
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception, match="apt-get install chromium"):
        browser()
