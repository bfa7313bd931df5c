#!/usr/bin/env python3
"""Downscale (and optionally crop) an 8-bit PNG for the README, with the
standard library only.

    scripts/thumbnail.py IN.png OUT.png --width 400 [--crop X Y W H]

The crop is in the input's pixels and is taken first; the width is the
output's (box filter: each output pixel is the mean of the input pixels it
covers).  Grey, grey+alpha, RGB and RGBA inputs are read; RGB is written.
"""
import argparse
import struct
import sys
import zlib


def read_png(path):
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        sys.exit(f'{path}: not a PNG file')
    i, idat, width = 8, b'', None
    while i < len(data):
        n, kind = struct.unpack('>I4s', data[i:i + 8])
        chunk = data[i + 8:i + 8 + n]
        if kind == b'IHDR':
            width, height, depth, colour, _, _, interlace = struct.unpack('>IIBBBBB', chunk)
            if depth != 8 or interlace != 0 or colour not in (0, 2, 4, 6):
                sys.exit(f'{path}: only 8-bit, non-interlaced grey or RGB(A) PNGs are read')
        elif kind == b'IDAT':
            idat += chunk
        i += 12 + n
    if width is None:
        sys.exit(f'{path}: no IHDR chunk')
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    raw = zlib.decompress(idat)
    stride = width * channels
    prev = bytearray(stride)
    rows, k = [], 0
    for _ in range(height):
        kind = raw[k]
        line = bytearray(raw[k + 1:k + 1 + stride])
        k += 1 + stride
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    rgb = []
    for line in rows:
        if channels == 3:
            rgb.append(line)
        else:
            out = bytearray()
            for x in range(width):
                px = line[x * channels:(x + 1) * channels]
                out += bytes(px[:3]) if channels >= 3 else bytes([px[0]] * 3)
            rgb.append(out)
    return width, height, rgb


def write_png(path, width, height, rows):
    def chunk(kind, body):
        return struct.pack('>I', len(body)) + kind + body + struct.pack('>I', zlib.crc32(kind + body) & 0xffffffff)
    raw = b''.join(b'\0' + bytes(r) for r in rows)
    with open(path, 'wb') as f:
        f.write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0)) +
                chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b''))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('input')
    ap.add_argument('output')
    ap.add_argument('--width', type=int, required=True, help='output width (px)')
    ap.add_argument('--crop', type=int, nargs=4, metavar=('X', 'Y', 'W', 'H'), help='input region to keep (px)')
    a = ap.parse_args()
    w, h, rows = read_png(a.input)
    x0, y0, cw, ch = a.crop if a.crop else (0, 0, w, h)
    if x0 < 0 or y0 < 0 or cw <= 0 or ch <= 0 or x0 + cw > w or y0 + ch > h:
        sys.exit(f'{a.input}: crop {x0} {y0} {cw} {ch} does not lie inside the {w} x {h} picture')
    if a.width <= 0:
        sys.exit('--width must be positive')
    ow = min(a.width, cw)
    oh = max(1, round(ch * ow / cw))
    out = []
    for oy in range(oh):
        ya, yb = y0 + oy * ch // oh, y0 + max(oy * ch // oh + 1, (oy + 1) * ch // oh)
        line = bytearray()
        for ox in range(ow):
            xa, xb = x0 + ox * cw // ow, x0 + max(ox * cw // ow + 1, (ox + 1) * cw // ow)
            n = (yb - ya) * (xb - xa)
            for c in range(3):
                s = 0
                for y in range(ya, yb):
                    r = rows[y]
                    s += sum(r[3 * x + c] for x in range(xa, xb))
                line.append(s // n)
        out.append(line)
    write_png(a.output, ow, oh, out)


if __name__ == '__main__':
    main()
