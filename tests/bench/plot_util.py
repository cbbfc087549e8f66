"""Small PIL line/scatter plots for the benchmark scripts (no matplotlib on the bench machines).

    from plot_util import Panel, Series, save
    p = Panel("iso, ch2better", "ms / frame", "PSNR dB", ylog=False)
    p.add(Series("threshold", [(12.0, 41.5, "8"), (9.0, 36.0, "32")]))
    save("plots/x.png", [p], title="...", subtitle="...")

A figure is one or more panels side by side (wrapping after `cols`), each with its own axes
(linear or log, "nice" 1-2-5 ticks, or explicit ticks), series drawn as lines with labelled
points, optional horizontal reference lines, and a legend. Values that a log axis cannot
show (0 or below) are drawn at the bottom of the axis, marked with an open circle, and the
axis says so ("0 at the floor").
"""
import math
import os

COLORS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (255, 127, 14), (148, 103, 189), (140, 86, 75),
          (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def font(size):
    from PIL import ImageFont
    for name in ("DejaVuSans.ttf", "LiberationSans-Regular.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            pass
    return ImageFont.load_default()


class Series:
    """points: [(x, y)] or [(x, y, label)]; drawn in order unless sort=True (by x)."""

    def __init__(self, label, points, color=None, sort=False, line=True, dashed=False):
        self.label = label
        pts = [tuple(p) + ("",) * (3 - len(p)) for p in points]
        self.points = sorted(pts, key=lambda p: p[0]) if sort else pts
        self.color = color
        self.line = line
        self.dashed = dashed


class Panel:
    def __init__(self, title, xlabel, ylabel, xlog=False, ylog=False, xlim=None, ylim=None, xticks=None,
                 yticks=None, note=""):
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel
        self.xlog, self.ylog = xlog, ylog
        self.xlim, self.ylim = xlim, ylim      # (lo, hi) or None: from the data
        self.xticks, self.yticks = xticks, yticks  # [(value, label)] or None: automatic
        self.note = note
        self.series = []
        self.hlines = []  # (y, label, color)

    def add(self, series):
        self.series.append(series)
        return self

    def hline(self, y, label, color=(200, 80, 80)):
        self.hlines.append((y, label, color))
        return self


def _nice_step(span, target):
    raw = span / max(1, target)
    mag = 10 ** math.floor(math.log10(raw)) if raw > 0 else 1.0
    for m in (1, 2, 2.5, 5, 10):
        if raw <= m * mag:
            return m * mag
    return 10 * mag


def _fmt(v):
    if v == 0:
        return "0"
    a = abs(v)
    if 1e4 <= a < 1e9:  # counts and bytes: 20k, 1.5M
        return f"{v / 1e3:g}k" if a < 1e6 else f"{v / 1e6:g}M"
    if a >= 1e9 or a < 1e-3:
        e = int(math.floor(math.log10(a)))
        m = v / 10 ** e
        return f"{m:g}e{e}" if abs(m - 1) > 1e-9 else f"1e{e}"
    return f"{v:g}"


class _Axis:
    def __init__(self, values, log, lim, ticks, lo_px, hi_px, target):
        self.log = log
        self.floored = False
        vals = [v for v in values if v is not None and math.isfinite(v)]
        if log:
            pos = [v for v in vals if v > 0]
            self.floored = len(pos) < len(vals)
            if lim:
                lo, hi = lim
            elif pos:
                lo, hi = min(pos), max(pos)
                lo, hi = 10 ** math.floor(math.log10(lo) + 1e-9), 10 ** math.ceil(math.log10(hi) - 1e-9)
                if lo == hi:
                    lo, hi = lo / 10, hi * 10
            else:
                lo, hi = 1e-3, 1.0
            if self.floored and not lim:
                lo = lo / 10  # a decade below the data for the values that are 0
            self.lo, self.hi = lo, hi
        else:
            if lim:
                lo, hi = lim
            else:
                lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
                if lo == hi:
                    lo, hi = lo - 1, hi + 1
                pad = 0.06 * (hi - lo)
                lo, hi = lo - pad, hi + pad
            self.lo, self.hi = lo, hi
        self.lo_px, self.hi_px = lo_px, hi_px
        self.ticks = ticks if ticks is not None else self._auto_ticks(target)

    def _auto_ticks(self, target):
        out = []
        if self.log:
            e0, e1 = math.floor(math.log10(self.lo) + 1e-9), math.ceil(math.log10(self.hi) - 1e-9)
            mults = (1, 2, 5) if e1 - e0 <= 3 else (1,)
            for e in range(e0, e1 + 1):
                for m in mults:
                    v = m * 10.0 ** e
                    if self.lo * (1 - 1e-9) <= v <= self.hi * (1 + 1e-9):
                        out.append((v, _fmt(v)))
            if self.floored:
                out = [(v, l) for v, l in out if v > self.lo * 1.01] + [(self.lo, "0")]
            return out
        step = _nice_step(self.hi - self.lo, target)
        v = math.ceil(self.lo / step - 1e-9) * step
        while v <= self.hi + 1e-9 * step:
            out.append((v, _fmt(round(v, 10))))
            v += step
        return out

    def px(self, v):
        if self.log:
            v = v if v > 0 else self.lo
            v = min(max(v, self.lo), self.hi)
            f = (math.log10(v) - math.log10(self.lo)) / (math.log10(self.hi) - math.log10(self.lo))
        else:
            f = (v - self.lo) / (self.hi - self.lo)
        return self.lo_px + f * (self.hi_px - self.lo_px)


def _dashed(d, pts, fill, width, dash=8):
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        length = math.hypot(x1 - x0, y1 - y0)
        n = max(1, int(length // dash))
        for k in range(0, n, 2):
            a, b = k / n, min(1.0, (k + 1) / n)
            d.line([x0 + a * (x1 - x0), y0 + a * (y1 - y0), x0 + b * (x1 - x0), y0 + b * (y1 - y0)], fill=fill,
                   width=width)


def _draw_panel(img, d, p, box, fonts):
    from PIL import Image, ImageDraw
    f_title, f_text, f_small = fonts
    x0, y0, x1, y1 = box
    right, top, bottom = x1 - 20, y0 + 40, y1 - 62
    xs = [pt[0] for s in p.series for pt in s.points]
    ys = [pt[1] for s in p.series for pt in s.points] + [h[0] for h in p.hlines]
    ay = _Axis(ys, p.ylog, p.ylim, p.yticks, bottom, top, 6)
    left = x0 + 40 + max([d.textlength(label, font=f_small) for _, label in ay.ticks] + [20])
    ax = _Axis(xs, p.xlog, p.xlim, p.xticks, left, right, 7)
    d.text((x0 + 10, y0 + 8), p.title, fill="black", font=f_title)
    for v, label in ax.ticks:
        X = ax.px(v)
        d.line([X, top, X, bottom], fill=(228, 228, 228))
        tw = d.textlength(label, font=f_small)
        d.text((X - tw / 2, bottom + 6), label, fill="black", font=f_small)
    for v, label in ay.ticks:
        Y = ay.px(v)
        d.line([left, Y, right, Y], fill=(228, 228, 228))
        tw = d.textlength(label, font=f_small)
        d.text((left - 8 - tw, Y - 8), label, fill="black", font=f_small)
    d.rectangle([left, top, right, bottom], outline="black")
    xl = p.xlabel + ("   (0 at the floor)" if ax.floored else "")
    tw = d.textlength(xl, font=f_text)
    d.text(((left + right) / 2 - tw / 2, bottom + 28), xl, fill="black", font=f_text)
    yl = p.ylabel + ("   (0 at the floor)" if ay.floored else "")
    tw = int(d.textlength(yl, font=f_text)) + 4
    tmp = Image.new("RGB", (tw, 22), "white")
    ImageDraw.Draw(tmp).text((2, 2), yl, fill="black", font=f_text)
    rot = tmp.rotate(90, expand=True)
    img.paste(rot, (int(x0 + 6), int((top + bottom) / 2 - rot.size[1] / 2)))
    for y, label, color in p.hlines:
        Y = ay.px(y)
        _dashed(d, [(left, Y), (right, Y)], color, 2)
        tw = d.textlength(label, font=f_small)
        d.text((right - tw - 6, Y - 18), label, fill=color, font=f_small)
    placed = []  # point labels already drawn (boxes), to move a new one off them
    screen = [(ax.px(x), ay.px(y)) for s in p.series for x, y, _ in s.points]
    for i, s in enumerate(p.series):
        c = s.color or COLORS[i % len(COLORS)]
        pts = [(ax.px(x), ay.px(y)) for x, y, _ in s.points]
        if s.line and len(pts) > 1:
            if s.dashed:
                _dashed(d, pts, c, 2)
            else:
                d.line(pts, fill=c, width=3)
        for (X, Y), (x, y, label) in zip(pts, s.points):
            floor = (p.ylog and not y > 0) or (p.xlog and not x > 0)
            if floor:
                d.ellipse([X - 5, Y - 5, X + 5, Y + 5], outline=c, width=2, fill="white")
            else:
                d.ellipse([X - 4, Y - 4, X + 4, Y + 4], fill=c)
            if label:
                tw = d.textlength(str(label), font=f_small)
                for dx, dy in ((7, -19), (7, 3), (-tw - 7, -19), (-tw - 7, 3), (7, -36), (-tw - 7, 20)):
                    bx = (X + dx, Y + dy, X + dx + tw, Y + dy + 15)
                    if not any(bx[0] < q[2] and q[0] < bx[2] and bx[1] < q[3] and q[1] < bx[3] for q in placed):
                        break
                placed.append(bx)
                d.text((bx[0], bx[1]), str(label), fill=c, font=f_small)
    # Legend: inside the axes, on white, in the corner that hides the fewest points and labels.
    rows = [(s.label, s.color or COLORS[i % len(COLORS)], s.dashed, s.line) for i, s in enumerate(p.series) if s.label]
    if rows:
        lw = max(d.textlength(r[0], font=f_small) for r in rows) + 44
        lh = 18 * len(rows) + 6

        def covered(lx, ly):
            n = sum(lx - 6 <= X <= lx + lw + 6 and ly - 6 <= Y <= ly + lh + 6 for X, Y in screen)
            return 3 * n + sum(lx < q[2] and q[0] < lx + lw and ly < q[3] and q[1] < ly + lh for q in placed)

        corners = [(left + 8, top + 8), (right - lw - 8, top + 8), (left + 8, bottom - lh - 8),
                   (right - lw - 8, bottom - lh - 8)]
        lx, ly = min(corners, key=lambda c: covered(*c))
        d.rectangle([lx, ly, lx + lw, ly + lh], fill="white", outline=(170, 170, 170))
        for k, (label, c, dashed, line) in enumerate(rows):
            Y = ly + 12 + 18 * k
            if not line:
                d.ellipse([lx + 14, Y - 4, lx + 22, Y + 4], fill=c)
            elif dashed:
                _dashed(d, [(lx + 6, Y), (lx + 30, Y)], c, 2, dash=5)
            else:
                d.line([lx + 6, Y, lx + 30, Y], fill=c, width=3)
            d.text((lx + 36, Y - 8), label, fill="black", font=f_small)
    if p.note:
        d.text((left, y1 - 18), p.note, fill=(90, 90, 90), font=f_small)


def save(path, panels, title, subtitle="", cols=None, panel_size=(640, 460)):
    """Draws the panels (left to right, `cols` per row) under a title and writes a PNG."""
    from PIL import Image, ImageDraw
    cols = cols or min(len(panels), 2)
    rows = (len(panels) + cols - 1) // cols
    pw, ph = panel_size
    head = 66 if subtitle else 44
    img = Image.new("RGB", (pw * cols, head + ph * rows), "white")
    d = ImageDraw.Draw(img)
    fonts = (font(16), font(14), font(12))
    d.text((12, 10), title, fill="black", font=font(19))
    if subtitle:
        d.text((12, 38), subtitle, fill=(80, 80, 80), font=fonts[2])
    for k, p in enumerate(panels):
        r, c = divmod(k, cols)
        _draw_panel(img, d, p, (c * pw, head + r * ph, (c + 1) * pw, head + (r + 1) * ph), fonts)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    img.save(path)
    return path
