"""Registers and spilled bytes per thread of each kernel in Warp's compiled cubins, no GPU needed.

Reads the cubins that benchmarks/aot_compile.py (or a CUDA run) writes into a Warp kernel cache.

    python benchmarks/cubin_registers.py CACHE_DIR [NAME_FILTER]

One JSON line per kernel: module folder, kernel, registers, frame bytes (the per-thread local
memory the compiler allocates: spills and local arrays), and the SMs' resident 256-thread
blocks that the registers allow (65536 registers per SM, at most 2048 threads). The values are
the cubin's own attributes (section ``.nv.info``: EIATTR_REGCOUNT 0x2f and EIATTR_FRAME_SIZE
0x11, each a (symbol, value) pair), so the GPU's figures (lane_variants.py's kernel_info) need
not wait for a device call.
"""

import json
import os
import struct
import sys

EIATTR_FRAME_SIZE, EIATTR_REGCOUNT = 0x11, 0x2F


def _sections(data: bytes):
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    sections = []
    for i in range(shnum):
        name, kind, _flags, _addr, offset, size, link, info, _align, entsize = struct.unpack_from(
            "<IIQQQQIIQQ", data, shoff + i * shentsize)
        sections.append(dict(name=name, kind=kind, offset=offset, size=size, link=link,
                             entsize=entsize))
    names = sections[shstrndx]["offset"]
    for s in sections:
        s["name"] = data[names + s["name"]:data.index(b"\0", names + s["name"])].decode()
    return sections


def kernel_attributes(path: str) -> dict:
    """{kernel name: {"registers": n, "frame_bytes": n}} of one cubin (ELF64)."""
    data = open(path, "rb").read()
    sections = _sections(data)
    symtab = next(s for s in sections if s["name"] == ".symtab")
    strtab = sections[symtab["link"]]["offset"]
    symbols = []
    for i in range(symtab["size"] // symtab["entsize"]):
        name, = struct.unpack_from("<I", data, symtab["offset"] + i * symtab["entsize"])
        symbols.append(data[strtab + name:data.index(b"\0", strtab + name)].decode())
    info = next(s for s in sections if s["name"] == ".nv.info")
    table = data[info["offset"]:info["offset"] + info["size"]]
    out = {}
    i = 0
    while i + 4 <= len(table):
        fmt, attribute, size = table[i], table[i + 1], struct.unpack_from("<H", table, i + 2)[0]
        if fmt != 4:  # only the (symbol, value) records are read; others hold no size
            i += 4
            continue
        if size == 8 and attribute in (EIATTR_REGCOUNT, EIATTR_FRAME_SIZE):
            symbol, value = struct.unpack_from("<II", table, i + 4)
            key = "registers" if attribute == EIATTR_REGCOUNT else "frame_bytes"
            out.setdefault(symbols[symbol], {})[key] = value
        i += 4 + size
    return out


def main():
    root = sys.argv[1]
    wanted = sys.argv[2] if len(sys.argv) > 2 else ""
    for folder, _dirs, files in sorted(os.walk(root)):
        for name in sorted(f for f in files if f.endswith(".cubin")):
            module = os.path.basename(folder)
            if wanted not in module:
                continue
            for kernel, values in kernel_attributes(os.path.join(folder, name)).items():
                registers = values.get("registers", 0)
                blocks = min(8, 65536 // max(256 * registers, 1)) if registers else None
                print(json.dumps({"module": module, "kernel": kernel.split("__locals__")[-1][:40],
                                  **values, "blocks_of_256_per_sm": blocks}))


if __name__ == "__main__":
    main()
