# SPDX-License-Identifier: Apache-2.0
"""The frame tag: a counter drawn as 16 black/white squares in a corner of every frame.

Read back from the framebuffer it proves which frame was presented; the display's timing
topic says which vehicle state that frame showed. On a rig the same patch can drive a
photodiode, adding scan-out and panel lag to the measured delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ['FrameTag']


@dataclass(frozen=True, slots=True)
class FrameTag:
    """Layout of the tag: `bits` squares of `cell_px` in a row from the top-left corner.

    Attributes
    ----------
    bits : int
        Counter bits (the counter is taken modulo 2**bits).
    cell_px : int
        Square side [px].
    margin_px : int
        Distance from the image's top and left edges [px].
    """

    bits: int = 16
    cell_px: int = 8
    margin_px: int = 0

    def pattern(self, counter: int) -> npt.NDArray[np.bool_]:
        """Bit k (least significant first) of ``counter mod 2**bits``: square k white."""
        c = int(counter) % (1 << self.bits)
        return np.array([(c >> k) & 1 for k in range(self.bits)], dtype=bool)

    def cells_px(self) -> list[tuple[int, int]]:
        """Top-left (x, y) of each square, in pixels from the image's top-left corner."""
        return [(self.margin_px + k * self.cell_px, self.margin_px) for k in range(self.bits)]

    def read(self, image: npt.NDArray[np.uint8]) -> int:
        """The counter in `image` ((h, w, 3) uint8, row 0 at the top).

        Each square's centre pixel is white when its mean level is over 127.
        """
        half = self.cell_px // 2
        value = 0
        for k, (x, y) in enumerate(self.cells_px()):
            if float(image[y + half, x + half].mean()) > 127.0:
                value |= 1 << k
        return value
