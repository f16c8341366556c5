"""Name forage's compiled functions for Linux ``perf`` (Numba has no profiler of its own).

    python benchmarks/perf_map.py record OUT.data -- python my_run.py   # profile a run
    perf report -i OUT.data --no-children --sort sym                    # time per function
    python benchmarks/perf_map.py annotate OUT.data _sense_and_decide   # per instruction

``record`` runs the command under ``perf record`` with this module imported first (through
``PYTHONPATH`` and a ``sitecustomize`` shim), so that the measured process catches the object code
of every compiled library as Numba loads it from the cache, reads its symbols with ``nm -S``, finds
where each was loaded (``get_function_address``) and, as it exits, writes ``/tmp/perf-<pid>.map``
(which ``perf report`` reads) and keeps the object files and an index beside ``OUT.data`` for
``annotate``. Names are shortened to Numba's qualified name and a tag of the signature.
"""

from __future__ import annotations

import argparse
import atexit
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

_LIBRARIES: list[tuple[Any, bytes]] = []


def short(name: str) -> str:
    """``_ZN6forage6engine4loop10_run_stepsB3v32...`` -> ``forage.engine.loop._run_steps@<tag>``."""
    if not name.startswith("_ZN"):
        return name[:80]
    parts, i = [], 3
    while i < len(name) and name[i].isdigit():
        digits = re.match(r"\d+", name[i:])
        assert digits is not None
        start = i + len(digits.group())
        parts.append(name[start : start + int(digits.group())])
        i = start + int(digits.group())
    return ".".join(parts) + f"@{abs(hash(name)) % 1000}"


def _symbols(obj: bytes) -> list[tuple[int, int, str]]:
    """(offset, size, name) of the functions an object file defines."""
    with tempfile.NamedTemporaryFile(suffix=".o") as f:
        f.write(obj)
        f.flush()
        out = subprocess.run(
            ["nm", "-S", "--defined-only", f.name], capture_output=True, text=True
        ).stdout
    found = []
    for line in out.splitlines():
        fields = line.split()
        if len(fields) == 4 and fields[2] in "tTwW":
            found.append((int(fields[0], 16), int(fields[1], 16), fields[3]))
    return found


def _write_map(folder: Path) -> None:
    """Write the perf map of this process, and its object files and index into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    index, lines = [], {}
    for k, (library, obj) in enumerate(_LIBRARIES):
        symbols = _symbols(obj)
        engine = library._codegen._engine
        bases: collections.Counter[int] = collections.Counter()
        for offset, _, name in symbols:  # a symbol's address less its offset: the section's base
            if engine.is_symbol_defined(name):
                address = engine.get_function_address(name)
                if address:
                    bases[address - offset] += 1
        if not bases:
            continue
        base = bases.most_common(1)[0][0]
        path = folder / f"{os.getpid()}-{k}.o"
        path.write_bytes(obj)
        for offset, size, name in symbols:
            lines[base + offset] = f"{base + offset:x} {size:x} {short(name)}\n"
            index.append((base + offset, size, short(name), str(path), offset))
    Path(f"/tmp/perf-{os.getpid()}.map").write_text("".join(lines[a] for a in sorted(lines)))
    (folder / f"index-{os.getpid()}.json").write_text(json.dumps(index))


def install(folder: Path) -> None:
    """Catch the object code Numba loads from now on; write the map when the process exits."""
    from numba.core import codegen

    original = codegen.CPUCodeLibrary._set_compiled_object

    def caught(self: Any, value: bytes) -> None:
        _LIBRARIES.append((self, bytes(value)))
        original(self, value)

    codegen.CPUCodeLibrary._set_compiled_object = caught  # type: ignore[method-assign]
    atexit.register(_write_map, folder)


def annotate(data: Path, wanted: str, top: int) -> None:
    """Print the samples per instruction of the functions whose short name contains ``wanted``."""
    script = subprocess.run(
        ["perf", "script", "-i", str(data), "-F", "pid,ip"], capture_output=True, text=True
    ).stdout
    samples: collections.Counter[int] = collections.Counter()
    pids = set()
    for line in script.splitlines():
        fields = line.split()
        if len(fields) == 2:
            pids.add(fields[0])
            samples[int(fields[1], 16)] += 1
    folder = data.with_suffix(".objects")
    for pid in pids:
        index_file = folder / f"index-{pid}.json"
        if not index_file.exists():
            continue
        for address, size, name, obj, offset in json.loads(index_file.read_text()):
            if wanted not in name:
                continue
            counts = {
                ip - address + offset: n for ip, n in samples.items() if 0 <= ip - address < size
            }
            if not counts:
                continue
            print(f"== {name}: {sum(counts.values())} samples, {size} bytes")
            listing = subprocess.run(
                [
                    "objdump",
                    "-d",
                    "--no-show-raw-insn",
                    f"--start-address={offset}",
                    f"--stop-address={offset + size}",
                    obj,
                ],
                capture_output=True,
                text=True,
            ).stdout
            rows = {}
            for row in listing.splitlines():
                head = row.strip().split(":", 1)[0]
                if re.fullmatch(r"[0-9a-f]+", head):
                    rows[int(head, 16)] = row.strip()[:100]
            for at in sorted(rows, key=lambda a: -counts.get(a, 0))[:top]:
                print(f"{counts.get(at, 0):7d} {rows[at]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    record = sub.add_parser("record", help="run a command under perf record, functions named")
    record.add_argument("data", type=Path, help="perf's output file")
    record.add_argument("command", nargs=argparse.REMAINDER, help="-- the command to profile")
    record.add_argument("--frequency", type=int, default=5000, help="samples per second")
    show = sub.add_parser("annotate", help="samples per instruction of some functions")
    show.add_argument("data", type=Path)
    show.add_argument("function", help="part of the functions' short names")
    show.add_argument("--top", type=int, default=30, help="instructions shown per function")
    args = parser.parse_args()
    if args.what == "annotate":
        annotate(args.data, args.function, args.top)
        return
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("record: no command given")
    shim = Path(tempfile.mkdtemp())
    (shim / "sitecustomize.py").write_text(
        f"import sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        f"import perf_map\nperf_map.install(__import__('pathlib').Path("
        f"{str(args.data.with_suffix('.objects'))!r}))\n"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(shim), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(
        ["perf", "record", "-F", str(args.frequency), "-o", str(args.data), *command], env=env
    )
    sys.exit(done.returncode)


if __name__ == "__main__":
    main()
