#!/usr/bin/env python3
"""Writes corners.png: a 2x2 8-bit RGB image whose corners tell the texture orientation.

Row 0 (the top of the image) is red, green; row 1 is blue, white. The textured OBJ tests read
it through assimp and OpenImageIO and check that the OBJ's v = 1 lands on row 0.
"""
import struct
import zlib
from pathlib import Path

WIDTH, HEIGHT = 2, 2
ROWS = [[(255, 0, 0), (0, 255, 0)], [(0, 0, 255), (255, 255, 255)]]


def chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def main() -> None:
    raw = b"".join(b"\x00" + bytes(c for pixel in row for c in pixel) for row in ROWS)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", WIDTH, HEIGHT, 8, 2, 0, 0, 0)) +
           chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    Path(__file__).with_name("corners.png").write_bytes(png)


if __name__ == "__main__":
    main()
