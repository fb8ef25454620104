"""A few numpy drawing primitives for the domains' ``rgb_array`` pictures (no pygame needed)."""

from __future__ import annotations

import numpy as np

#: colours (RGB)
WHITE, BLACK, GREY = (255, 255, 255), (0, 0, 0), (170, 170, 170)
RED, GREEN, BLUE, YELLOW = (220, 40, 40), (40, 170, 60), (50, 90, 220), (240, 200, 40)


class Canvas:
    """An ``(height, width, 3)`` uint8 picture of the world rectangle ``[x0, x1] x [y0, y1]`` (y up).

    :param size: ``(height, width)`` in pixels.
    :param bounds: ``(x0, x1, y0, y1)`` of the world drawn.
    :param background: the fill colour.
    """

    def __init__(self, size: tuple[int, int], bounds: tuple[float, float, float, float], background=WHITE) -> None:
        self.height, self.width = size
        self.x0, self.x1, self.y0, self.y1 = bounds
        self.image = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self.image[:] = background

    def _cols(self, xa: float, xb: float) -> slice:
        scale = self.width / (self.x1 - self.x0)
        lo, hi = sorted(((xa - self.x0) * scale, (xb - self.x0) * scale))
        return slice(max(0, int(np.floor(lo))), min(self.width, max(int(np.ceil(hi)), int(np.floor(lo)) + 1)))

    def _rows(self, ya: float, yb: float) -> slice:
        scale = self.height / (self.y1 - self.y0)
        lo, hi = sorted(((self.y1 - ya) * scale, (self.y1 - yb) * scale))
        return slice(max(0, int(np.floor(lo))), min(self.height, max(int(np.ceil(hi)), int(np.floor(lo)) + 1)))

    def rect(self, xa: float, ya: float, xb: float, yb: float, colour) -> None:
        """Fill the world rectangle between corners ``(xa, ya)`` and ``(xb, yb)`` (at least one pixel)."""
        self.image[self._rows(ya, yb), self._cols(xa, xb)] = colour

    def disc(self, x: float, y: float, radius: float, colour) -> None:
        """Fill the world disc of ``radius`` around ``(x, y)`` (at least one pixel)."""
        rows, cols = self._rows(y - radius, y + radius), self._cols(x - radius, x + radius)
        ys = self.y1 - (np.arange(rows.start, rows.stop) + 0.5) * (self.y1 - self.y0) / self.height
        xs = self.x0 + (np.arange(cols.start, cols.stop) + 0.5) * (self.x1 - self.x0) / self.width
        inside = (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= radius**2
        if not inside.any():
            inside[inside.shape[0] // 2, inside.shape[1] // 2] = True
        self.image[rows, cols][inside] = colour
