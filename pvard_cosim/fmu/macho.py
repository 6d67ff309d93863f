"""A universal ("fat") Mach-O from single-architecture dylibs, so that darwin64 serves both
Intel and Apple-silicon Macs (zig builds one architecture at a time; lipo is not at hand)."""

import struct

FAT_MAGIC = 0xCAFEBABE
ALIGN = 14  # 16 KiB, what lipo uses for arm64 slices (and more than x86_64 needs)


def fat_binary(slices):
    """Bytes of a fat Mach-O holding the given thin Mach-O images (bytes)."""
    header = struct.pack(">II", FAT_MAGIC, len(slices))
    table, body = b"", b""
    offset = _round_up(len(header) + 20 * len(slices))
    for image in slices:
        cputype, cpusubtype = struct.unpack_from("<ii", image, 4)  # after the thin magic
        table += struct.pack(">iiIII", cputype, cpusubtype & 0x00FFFFFF, offset, len(image), ALIGN)
        padding = offset - len(header) - 20 * len(slices) - len(body)
        body += b"\0" * padding + image
        offset = _round_up(offset + len(image))
    return header + table + body


def _round_up(value):
    return (value + (1 << ALIGN) - 1) >> ALIGN << ALIGN
