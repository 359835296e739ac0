"""Seeded procedural grayscale textures with real corner structure (so FAST fires): façades, bricks, paving,
asphalt, vehicles, clothing, foliage, sky. Each function takes a numpy Generator and returns `(H, W)` uint8."""

from __future__ import annotations

import cv2
import numpy as np


def _noise(rng: np.random.Generator, shape: tuple[int, int], scale_px: float, amplitude: float) -> np.ndarray:
    """Smooth value noise: blurred white noise, zero mean, std about `amplitude`."""
    white = rng.standard_normal(shape).astype(np.float32)
    smooth = cv2.GaussianBlur(white, (0, 0), scale_px) if scale_px > 0 else white
    return smooth * (amplitude / (smooth.std() + 1e-6))


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(img, 0, 255).astype(np.uint8)


def facade(rng: np.random.Generator, width_px: int = 512, height_px: int = 512) -> np.ndarray:
    """A building front: plaster or brick, a grid of framed windows with sills, a door-sized dark block."""
    base = rng.uniform(110, 200)
    img = base + _noise(rng, (height_px, width_px), 2.0, 8.0)
    if rng.random() < 0.5:  # brick courses
        row_h = int(rng.integers(6, 10))
        img[::row_h] -= 35
        for r in range(0, height_px, row_h):
            off = (r // row_h % 2) * 9
            img[r : r + row_h, off::18] -= 30
    n_cols, n_rows = int(rng.integers(3, 7)), int(rng.integers(3, 6))
    cell_w, cell_h = width_px / n_cols, height_px / n_rows
    for i in range(n_cols):
        for j in range(n_rows):
            x0, y0 = int(i * cell_w + cell_w * 0.22), int(j * cell_h + cell_h * 0.2)
            x1, y1 = int((i + 1) * cell_w - cell_w * 0.22), int((j + 1) * cell_h - cell_h * 0.25)
            glass = rng.uniform(20, 80)
            cv2.rectangle(img, (x0 - 4, y0 - 4), (x1 + 4, y1 + 4), base + rng.uniform(30, 55), -1)
            cv2.rectangle(img, (x0, y0), (x1, y1), glass, -1)
            cv2.line(img, ((x0 + x1) // 2, y0), ((x0 + x1) // 2, y1), glass + 90, 2)
            if rng.random() < 0.5:
                cv2.line(img, (x0, (y0 + y1) // 2), (x1, (y0 + y1) // 2), glass + 90, 2)
            cv2.rectangle(img, (x0 - 6, y1 + 4), (x1 + 6, y1 + 9), base - 50, -1)
    return _to_u8(img)


def wall(rng: np.random.Generator, width_px: int = 384, height_px: int = 128) -> np.ndarray:
    """A low wall: concrete blocks with scattered rectangles (posters, stains)."""
    img = rng.uniform(90, 170) + _noise(rng, (height_px, width_px), 1.5, 10.0)
    block_w, block_h = int(rng.integers(24, 40)), int(rng.integers(14, 22))
    img[::block_h] -= 40
    for r in range(0, height_px, block_h):
        img[r : r + block_h, (r // block_h % 2) * block_w // 2 :: block_w] -= 40
    for _ in range(int(rng.integers(3, 8))):
        x, y = int(rng.integers(0, width_px - 30)), int(rng.integers(0, height_px - 20))
        w, h = int(rng.integers(15, 60)), int(rng.integers(10, 40))
        cv2.rectangle(img, (x, y), (x + w, y + h), float(rng.uniform(20, 240)), -1)
    return _to_u8(img)


def asphalt(rng: np.random.Generator, width_px: int = 256, height_px: int = 128, lanes: bool = True) -> np.ndarray:
    """Road surface: gravel speckle, patches, dashed lane lines (texture x runs along the road)."""
    img = 85 + _noise(rng, (height_px, width_px), 0.8, 14.0) + _noise(rng, (height_px, width_px), 8.0, 10.0)
    for _ in range(int(rng.integers(2, 6))):  # repair patches with sharp corners
        x, y = int(rng.integers(0, width_px - 20)), int(rng.integers(0, height_px - 20))
        cv2.rectangle(img, (x, y), (x + int(rng.integers(10, 50)), y + int(rng.integers(8, 30))), 60.0, -1)
    if lanes:
        mid = height_px // 2
        for x in range(0, width_px, 64):
            cv2.rectangle(img, (x, mid - 2), (x + 32, mid + 2), 225.0, -1)
        img[3:6] = 215
        img[-6:-3] = 215
    return _to_u8(img)


def paving(rng: np.random.Generator, width_px: int = 256, height_px: int = 96) -> np.ndarray:
    """Sidewalk: square tiles with dark joints and a curb line."""
    img = rng.uniform(130, 175) + _noise(rng, (height_px, width_px), 1.0, 9.0)
    tile = int(rng.integers(14, 22))
    for r in range(0, height_px, tile):
        for c in range(0, width_px, tile):
            img[r : r + tile, c : c + tile] += rng.uniform(-18, 18)
    img[::tile] -= 45
    img[:, ::tile] -= 45
    img[:4] = 200
    return _to_u8(img)


def metal(rng: np.random.Generator, width_px: int = 16, height_px: int = 256) -> np.ndarray:
    """A pole: dark paint with reflective bands."""
    img = np.full((height_px, width_px), rng.uniform(50, 90), np.float32) + _noise(rng, (height_px, width_px), 1, 5)
    for y in rng.integers(0, height_px - 8, 4):
        img[y : y + 6] = 210
    return _to_u8(img)


def sign(rng: np.random.Generator, width_px: int = 96, height_px: int = 72) -> np.ndarray:
    """A traffic sign: white plate, dark border, symbol blocks."""
    img = np.full((height_px, width_px), 230.0, np.float32)
    cv2.rectangle(img, (0, 0), (width_px - 1, height_px - 1), 30.0, 6)
    for _ in range(3):
        x, y = int(rng.integers(12, width_px - 30)), int(rng.integers(12, height_px - 25))
        cv2.rectangle(img, (x, y), (x + int(rng.integers(8, 18)), y + int(rng.integers(6, 12))), 20.0, -1)
    return _to_u8(img)


def vehicle_side(rng: np.random.Generator, width_px: int = 256, height_px: int = 96) -> np.ndarray:
    """A car/bus side or end: paint, a window band with pillars, dark wheel blocks, a bumper line."""
    paint = float(rng.uniform(40, 220))
    img = paint + _noise(rng, (height_px, width_px), 3.0, 6.0)
    y0, y1 = int(height_px * 0.12), int(height_px * 0.45)
    cv2.rectangle(img, (int(width_px * 0.06), y0), (int(width_px * 0.94), y1), 35.0 if paint > 110 else 190.0, -1)
    for x in np.linspace(width_px * 0.06, width_px * 0.94, int(rng.integers(3, 7))):
        cv2.rectangle(img, (int(x) - 3, y0), (int(x) + 3, y1), paint, -1)
    for x in (width_px * 0.2, width_px * 0.8):
        cv2.rectangle(img, (int(x) - 14, int(height_px * 0.72)), (int(x) + 14, height_px - 1), 15.0, -1)
    cv2.line(img, (0, int(height_px * 0.62)), (width_px - 1, int(height_px * 0.62)), 255.0 - paint, 3)
    return _to_u8(img)


def advert(rng: np.random.Generator, width_px: int = 384, height_px: int = 128) -> np.ndarray:
    """A bus or van side wrapped in adverts: a window band, then poster panels with blocky lettering and
    pictures (plenty of corners, as on real city buses)."""
    img = vehicle_side(rng, width_px, height_px).astype(np.float32)
    y0, y1 = int(height_px * 0.5), int(height_px * 0.95)
    x = int(width_px * 0.02)
    while x < width_px * 0.9:
        w = int(rng.integers(width_px // 6, width_px // 3))
        cv2.rectangle(img, (x, y0), (min(x + w, width_px - 4), y1), float(rng.uniform(20, 235)), -1)
        for _ in range(int(rng.integers(10, 20))):  # letters and picture blocks
            bx, by = int(rng.integers(x, x + max(w - 12, 1))), int(rng.integers(y0, y1 - 6))
            bw, bh = int(rng.integers(4, 14)), int(rng.integers(4, 10))
            cv2.rectangle(img, (bx, by), (bx + bw, by + bh), float(rng.uniform(0, 255)), -1)
        x += w + int(rng.integers(4, 12))
    return _to_u8(img)


def clothing(rng: np.random.Generator, width_px: int = 48, height_px: int = 140) -> np.ndarray:
    """A pedestrian billboard: head block, top and trousers with stripes or checks."""
    img = np.full((height_px, width_px), rng.uniform(60, 200), np.float32)
    cv2.rectangle(img, (width_px // 3, 0), (2 * width_px // 3, height_px // 8), float(rng.uniform(120, 200)), -1)
    top = float(rng.uniform(20, 235))
    cv2.rectangle(img, (0, height_px // 8), (width_px - 1, height_px // 2), top, -1)
    stripe = int(rng.integers(4, 9))
    img[height_px // 8 : height_px // 2 : stripe * 2] = 255 - top
    cv2.rectangle(img, (4, height_px // 2), (width_px - 5, height_px - 1), float(rng.uniform(20, 120)), -1)
    return _to_u8(img)


def patterned_clothing(rng: np.random.Generator, width_px: int = 48, height_px: int = 140) -> np.ndarray:
    """A pedestrian billboard in patterned clothes (checks, prints) with a bag: `clothing` plus high-contrast
    blocks, so a person close to the camera gives as many corners as a façade."""
    img = clothing(rng, width_px, height_px).astype(np.float32)
    cell = int(rng.integers(5, 9))
    for y in range(height_px // 8, height_px - 2, cell):
        for x in range(0, width_px, cell):
            if rng.random() < 0.5:
                cv2.rectangle(img, (x, y), (x + cell - 2, y + cell - 2), float(rng.uniform(0, 255)), -1)
    bx, by = int(rng.integers(0, width_px // 2)), int(rng.integers(height_px // 4, height_px // 2))
    cv2.rectangle(img, (bx, by), (bx + width_px // 3, by + height_px // 6), float(rng.uniform(0, 255)), -1)
    return _to_u8(img)


def foliage(rng: np.random.Generator, width_px: int = 128, height_px: int = 160) -> np.ndarray:
    """Leaves: many small blobs of random brightness (changes completely with the generator)."""
    img = 70 + _noise(rng, (height_px, width_px), 2.0, 20.0)
    for _ in range(160):
        c = (int(rng.integers(0, width_px)), int(rng.integers(0, height_px)))
        cv2.circle(img, c, int(rng.integers(2, 7)), float(rng.uniform(20, 170)), -1)
    return _to_u8(img)


def sky(rng: np.random.Generator, width_px: int, height_px: int, cloudy: bool = True) -> np.ndarray:
    """Sky: a vertical brightness gradient with drifting clouds when `cloudy`."""
    gradient = np.linspace(235, 190, height_px, dtype=np.float32)[:, None] * np.ones((1, width_px), np.float32)
    if cloudy:
        gradient += np.maximum(_noise(rng, (height_px, width_px), 12.0, 25.0), 0) + _noise(
            rng, (height_px, width_px), 0, 3
        )
    return _to_u8(gradient)


def checkerboard(squares: tuple[int, int] = (8, 6), square_px: int = 32) -> np.ndarray:
    """A black-and-white checkerboard with a white border of one square (for projection tests)."""
    cols, rows = squares
    board = (np.indices((rows, cols)).sum(0) % 2 * 255).astype(np.uint8)
    board = np.kron(board, np.ones((square_px, square_px), np.uint8))
    return np.pad(board, square_px, constant_values=255)
