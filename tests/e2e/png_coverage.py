#!/usr/bin/env python3
"""png_coverage.py IMAGE.png: prints 'coverage=F distinct=N mean_luma=L' for an 8-bit RGBA
or RGB PNG, where coverage is the fraction of pixels that differ from the top-left pixel
(the background), distinct counts colours and mean_luma is the mean luma (0-255) of the
covered pixels. Standard library only (zlib), so it runs wherever python3 does."""
import struct
import sys
import zlib


def load(path):
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        raise SystemExit(f'{path}: not a PNG')
    pos, idat = 8, b''
    while pos < len(data):
        length, kind = struct.unpack('>I4s', data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b'IHDR':
            width, height, depth, colour = struct.unpack('>IIBB', chunk[:10])
        elif kind == b'IDAT':
            idat += chunk
    if depth != 8 or colour not in (2, 6):
        raise SystemExit(f'{path}: only 8-bit RGB/RGBA PNGs are read here')
    bpp = 4 if colour == 6 else 3
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        ftype = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if ftype == 1:
                line[x] = (line[x] + a) & 255
            elif ftype == 2:
                line[x] = (line[x] + b) & 255
            elif ftype == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, b''.join(rows)


def main():
    width, height, bpp, px = load(sys.argv[1])
    n = width * height
    background = px[0:bpp]
    colours, covered, luma = set(), 0, 0.0
    for i in range(n):
        p = px[bpp * i:bpp * i + bpp]
        colours.add(p)
        if p != background:
            covered += 1
            luma += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
    mean = luma / covered if covered else 0.0
    print(f'coverage={covered / n:.4f} distinct={len(colours)} mean_luma={mean:.1f}')


main()
