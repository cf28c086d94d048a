"""The highest GLIBC_x.y symbol version an ELF shared library requires.

Read from the library's version-needs section (SHT_GNU_verneed, what
`objdump -T` and `readelf -V` print), so it sees exactly what the dynamic
loader checks when a master opens the FMU. No external tool is needed.

    python tools/glibc_floor.py [--max 2.17] LIB_OR_FMU...

exits non-zero if any binary (an .so, or every binaries/*/*.so inside an
.fmu) needs a newer glibc than --max.
"""

import argparse
import re
import struct
import sys
import zipfile

SHT_GNU_VERNEED = 0x6FFFFFFE


def required_versions(elf: bytes):
    """{library: {version names}} from the ELF64 little-endian image `elf`."""
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise ValueError("not a 64-bit little-endian ELF file")
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", elf, 0x3A)

    def section(i):
        (_name, sh_type, _flags, _addr, offset, size, link, info, _align,
         _entsize) = struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize)
        return sh_type, offset, size, link, info

    def cstr(offset):
        return elf[offset:elf.index(b"\0", offset)].decode()

    needs = {}
    for i in range(shnum):
        sh_type, offset, _size, link, count = section(i)
        if sh_type != SHT_GNU_VERNEED:
            continue
        strtab = section(link)[1]
        entry = offset
        for _ in range(count):
            _ver, cnt, file_, aux, nxt = struct.unpack_from("<HHIII", elf, entry)
            names = needs.setdefault(cstr(strtab + file_), set())
            a = entry + aux
            for _ in range(cnt):
                _hash, _flags, _other, name, anext = struct.unpack_from("<IHHII", elf, a)
                names.add(cstr(strtab + name))
                a += anext
            entry += nxt
    return needs


def glibc_version(elf: bytes):
    """The highest GLIBC_x.y any library of `elf`'s needs names, as a tuple
    (e.g. (2, 17)); (0,) if it names none."""
    found = [(0,)]
    for names in required_versions(elf).values():
        for n in names:
            m = re.fullmatch(r"GLIBC_(\d+(?:\.\d+)*)", n)
            if m:
                found.append(tuple(int(x) for x in m.group(1).split(".")))
    return max(found)


def binaries(path):
    """(label, bytes) of `path`, or of every binaries/*/*.so in an FMU."""
    if path.endswith(".fmu"):
        with zipfile.ZipFile(path) as z:
            for n in z.namelist():
                if n.startswith("binaries/") and n.endswith(".so"):
                    yield f"{path}:{n}", z.read(n)
    else:
        with open(path, "rb") as f:
            yield path, f.read()


def text(v):
    return ".".join(str(x) for x in v)


def check(paths, floor):
    """Prints each binary's requirement; returns the ones above `floor`."""
    too_new = []
    for p in paths:
        for label, elf in binaries(p):
            v = glibc_version(elf)
            ok = v <= floor
            print(f"  {label}: needs GLIBC_{text(v)} [{'ok' if ok else 'above ' + text(floor)}]")
            if not ok:
                too_new.append(label)
    return too_new


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max", default="2.17", help="the glibc floor (default 2.17)")
    ap.add_argument("paths", nargs="+")
    a = ap.parse_args()
    floor = tuple(int(x) for x in a.max.split("."))
    bad = check(a.paths, floor)
    if bad:
        raise SystemExit(f"needs a glibc newer than {a.max}: {', '.join(bad)}")


if __name__ == "__main__":
    sys.exit(main())
