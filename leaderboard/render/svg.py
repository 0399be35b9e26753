"""Minimal SVG plotting for the static leaderboard page (no JavaScript, no network, no fonts).

Plots are strings of SVG that the page inlines. An :class:`Axes` maps data coordinates to
pixels inside a frame with ticks and labels; the drawing methods append elements. Every mark
carries a ``class`` (``mark``, ``errorbar``, ``cell``) so that a browser test can count what was
drawn.
"""

from __future__ import annotations

import math
from html import escape

#: Okabe-Ito colours (colour-blind safe), then a few more
PALETTE = (
    "#0072B2",
    "#D55E00",
    "#009E73",
    "#CC79A7",
    "#E69F00",
    "#56B4E9",
    "#000000",
    "#F0E442",
    "#999999",
    "#882255",
)


#: viridis, without its pale yellow end (legible on white)
SEQUENTIAL = ("#440154", "#414487", "#2a788e", "#22a884", "#7ad151")


def color(i: int) -> str:
    return PALETTE[i % len(PALETTE)]


def sequential(i: int, n: int) -> str:
    """The i-th of n ordered colours (dark to light)."""
    if n <= 1:
        return SEQUENTIAL[0]
    return SEQUENTIAL[round(i * (len(SEQUENTIAL) - 1) / (n - 1))]


def nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """About ``n`` round tick values covering [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(1, n)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    start = math.floor(lo / step) * step
    ticks = []
    v = start
    while v <= hi + 1e-9 * step:
        if v >= lo - 1e-9 * step:
            ticks.append(round(v, 12))
        v += step
    return ticks


def fmt(v: float) -> str:
    return f"{v:g}"


class Axes:
    """A plot frame of ``width`` x ``height`` pixels for data ranges ``xlim`` x ``ylim``."""

    def __init__(
        self,
        width: int,
        height: int,
        xlim,
        ylim,
        title: str = "",
        xlabel: str = "",
        ylabel: str = "",
        margin=(48, 16, 30, 44),
        equal: bool = False,
    ):
        self.w, self.h = width, height
        self.ml, self.mr, self.mt, self.mb = margin
        self.xlim, self.ylim = (float(xlim[0]), float(xlim[1])), (float(ylim[0]), float(ylim[1]))
        if equal:  # same metres per pixel on both axes, centred
            pw, ph = self.pw, self.ph
            sx = (self.xlim[1] - self.xlim[0]) / pw
            sy = (self.ylim[1] - self.ylim[0]) / ph
            s = max(sx, sy)
            cx, cy = sum(self.xlim) / 2, sum(self.ylim) / 2
            self.xlim = (cx - s * pw / 2, cx + s * pw / 2)
            self.ylim = (cy - s * ph / 2, cy + s * ph / 2)
        self.parts: list[str] = []
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel

    @property
    def pw(self) -> float:
        return self.w - self.ml - self.mr

    @property
    def ph(self) -> float:
        return self.h - self.mt - self.mb

    def x(self, v: float) -> float:
        return self.ml + (v - self.xlim[0]) / (self.xlim[1] - self.xlim[0]) * self.pw

    def y(self, v: float) -> float:
        return self.mt + (1 - (v - self.ylim[0]) / (self.ylim[1] - self.ylim[0])) * self.ph

    def frame(self, xticks=None, yticks=None) -> None:
        p = self.parts
        p.append(
            f'<rect x="{self.ml}" y="{self.mt}" width="{self.pw:.1f}" height="{self.ph:.1f}" '
            'fill="#fff" stroke="#888"/>'
        )
        for t in xticks if xticks is not None else nice_ticks(*self.xlim):
            if self.xlim[0] - 1e-12 <= t <= self.xlim[1] + 1e-12:
                xx = self.x(t)
                p.append(
                    f'<line x1="{xx:.1f}" y1="{self.mt}" x2="{xx:.1f}" '
                    f'y2="{self.mt + self.ph:.1f}" stroke="#eee"/>'
                )
                p.append(
                    f'<text x="{xx:.1f}" y="{self.mt + self.ph + 14:.1f}" '
                    f'text-anchor="middle">{fmt(t)}</text>'
                )
        for t in yticks if yticks is not None else nice_ticks(*self.ylim):
            if self.ylim[0] - 1e-12 <= t <= self.ylim[1] + 1e-12:
                yy = self.y(t)
                p.append(
                    f'<line x1="{self.ml}" y1="{yy:.1f}" x2="{self.ml + self.pw:.1f}" '
                    f'y2="{yy:.1f}" stroke="#eee"/>'
                )
                p.append(
                    f'<text x="{self.ml - 4}" y="{yy + 4:.1f}" text-anchor="end">{fmt(t)}</text>'
                )
        if self.title:
            p.append(
                f'<text x="{self.ml + self.pw / 2:.1f}" y="{self.mt - 10}" '
                f'text-anchor="middle" font-weight="bold">{escape(self.title)}</text>'
            )
        if self.xlabel:
            p.append(
                f'<text x="{self.ml + self.pw / 2:.1f}" y="{self.h - 4}" '
                f'text-anchor="middle">{escape(self.xlabel)}</text>'
            )
        if self.ylabel:
            cy = self.mt + self.ph / 2
            p.append(
                f'<text x="12" y="{cy:.1f}" text-anchor="middle" '
                f'transform="rotate(-90 12 {cy:.1f})">{escape(self.ylabel)}</text>'
            )

    def polyline(self, xs, ys, stroke: str, width: float = 1.5, dash: str = "") -> None:
        pts = " ".join(
            f"{self.x(a):.1f},{self.y(b):.1f}" for a, b in zip(xs, ys, strict=True) if b is not None
        )
        d = f' stroke-dasharray="{dash}"' if dash else ""
        self.parts.append(
            f'<polyline points="{pts}" fill="none" stroke="{stroke}" stroke-width="{width}"{d}/>'
        )

    def circle(
        self,
        x: float,
        y: float,
        r: float,
        fill: str,
        stroke: str = "none",
        title: str = "",
        cls: str = "mark",
        opacity: float = 1.0,
    ) -> None:
        t = f"<title>{escape(title)}</title>" if title else ""
        self.parts.append(
            f'<circle class="{cls}" cx="{self.x(x):.1f}" cy="{self.y(y):.1f}" '
            f'r="{r}" fill="{fill}" stroke="{stroke}" fill-opacity="{opacity}">'
            f"{t}</circle>"
        )

    def data_circle(self, x: float, y: float, r_data: float, stroke: str, dash: str = "") -> None:
        """A circle of radius ``r_data`` in data units (equal axes)."""
        r = r_data / (self.xlim[1] - self.xlim[0]) * self.pw
        d = f' stroke-dasharray="{dash}"' if dash else ""
        self.parts.append(
            f'<circle cx="{self.x(x):.1f}" cy="{self.y(y):.1f}" r="{r:.1f}" '
            f'fill="none" stroke="{stroke}"{d}/>'
        )

    def errorbar(self, x: float, lo: float, hi: float, stroke: str) -> None:
        xx, y0, y1 = self.x(x), self.y(lo), self.y(hi)
        self.parts.append(
            f'<path class="errorbar" d="M{xx:.1f},{y0:.1f}V{y1:.1f}M{xx - 3:.1f},{y0:.1f}'
            f'H{xx + 3:.1f}M{xx - 3:.1f},{y1:.1f}H{xx + 3:.1f}" stroke="{stroke}" '
            'fill="none"/>'
        )

    def text(self, x: float, y: float, s: str, anchor: str = "start", px: bool = False) -> None:
        xx, yy = (x, y) if px else (self.x(x), self.y(y))
        self.parts.append(
            f'<text x="{xx:.1f}" y="{yy:.1f}" text-anchor="{anchor}">{escape(s)}</text>'
        )

    def svg(self, label: str) -> str:
        return svg(self.w, self.h, "".join(self.parts), label)


def svg(width: int, height: int, body: str, label: str) -> str:
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" class="plot" width="{width}" '
        f'height="{height}" viewBox="0 0 {width} {height}" role="img" '
        f'aria-label="{escape(label)}" font-family="sans-serif" font-size="11">'
        f"<title>{escape(label)}</title>{body}</svg>"
    )


def legend(items: list[tuple[str, str]], width: int, x0: int = 8, y0: int = 14) -> str:
    """A one-row legend (label, colour) as an SVG strip."""
    parts, x = [], x0
    for label, c in items:
        parts.append(f'<rect x="{x}" y="{y0 - 9}" width="10" height="10" fill="{c}"/>')
        parts.append(f'<text x="{x + 14}" y="{y0}">{escape(label)}</text>')
        x += 24 + 7 * len(label)
    return svg(max(width, x), y0 + 8, "".join(parts), "legend")


def heat(value: float, lo: float, hi: float) -> str:
    """A colour from pale yellow (lo) to dark red (hi), for the error matrix."""
    if value is None or not math.isfinite(value):
        return "#ddd"
    f = 0.0 if hi <= lo else min(1.0, max(0.0, (value - lo) / (hi - lo)))
    stops = ((255, 247, 188), (254, 196, 79), (236, 112, 20), (153, 52, 4))
    k = min(len(stops) - 2, int(f * (len(stops) - 1)))
    t = f * (len(stops) - 1) - k
    rgb = [round(a + (b - a) * t) for a, b in zip(stops[k], stops[k + 1], strict=True)]
    return "#" + "".join(f"{c:02x}" for c in rgb)
