#!/usr/bin/env python3
"""Sorts ThreadSanitizer's reports (deploy/sanitize.sh tsan writes them to LOG_DIR) by whose
code they are in, and exits 1 when any is the project's.

A report names the stacks of the accesses (or locks) that race. For each stack the first frame
that is neither a sanitizer interceptor nor a system header (inlined into its caller, so it says
nothing of whose code ran) decides: a file under SOURCE_DIR is the project's (its generated
protobuf code included), anything else (Debian's gRPC, protobuf, absl, TBB, OpenMP, GDAL, the
C++ runtime) is a system library's. A report is
- the project's when every stack is: both sides run instrumented code, so TSan sees all the
  synchronisation there is and the race is real;
- at the boundary when some stacks are the project's and some a library's, or when the memory
  raced on is a block an uninstrumented library allocated (a buffer gRPC allocates, which the
  project's code on one thread writes a message into and on another parses it from): an
  object handed between threads inside that library (a call gRPC allocates on one thread and
  gives its handler on another through its completion queue) looks unsynchronised to TSan,
  which cannot see that library's locks; these are listed by the project's function, not failed;
- a system library's when no stack is the project's.

Usage: tsan_reports.py LOG_DIR SOURCE_DIR
"""
import collections
import os
import re
import sys

FRAME = re.compile(r"^\s+#\d+ (?P<function>.*?) (?P<file>\S+?)(:\d+(:\d+)?)? \((?P<module>[^)]*)\)$")
STACK_HEAD = re.compile(r"^  \S.*:$")  # "  Write of size 8 at 0x... by thread T2:"


def reports_in(path):
    """Yields (kind, [stacks of frames], the stack that allocated the block raced on or None)
    for each report of one log file."""
    kind, stacks, allocation = None, [], None
    with open(path, errors="replace") as log:
        for line in log:
            line = line.rstrip("\n")
            if line.startswith("WARNING: ThreadSanitizer:"):
                kind = re.sub(r" \(pid=\d+\)", "", line.split(":", 2)[2].strip())
                stacks, allocation = [], None
            elif line.startswith("SUMMARY: ThreadSanitizer") and kind:
                yield kind, stacks, allocation
                kind, stacks, allocation = None, [], None
            elif kind is None:
                continue
            elif STACK_HEAD.match(line):
                # Where a thread, a mutex or a block was made, or a sleep TSan took for
                # synchronisation, says nothing of whose code races.
                made = (line.startswith(("  Location", "  Thread", "  As if synchronized")) or
                        "created at" in line)
                if line.startswith("  Location is heap block"):
                    allocation = []
                    stacks.append(allocation)  # its frames go there, not into a racing stack
                else:
                    stacks.append(None if made else [])
            elif stacks and stacks[-1] is not None and (m := FRAME.match(line)):
                stacks[-1].append(m.groupdict())


def deciding_frame(stack):
    for frame in stack:
        if "libtsan" in frame["module"] or frame["file"].startswith("/usr/include/"):
            continue
        return frame
    return None


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    log_dir, source = sys.argv[1], os.path.realpath(sys.argv[2]) + os.sep
    kinds = collections.Counter()
    by_library = collections.Counter()
    boundary = collections.defaultdict(collections.Counter)  # the project's file: functions
    project = []
    files = sorted(os.listdir(log_dir)) if os.path.isdir(log_dir) else []
    for name in files:
        for kind, stacks, allocation in reports_in(os.path.join(log_dir, name)):
            kinds[kind] += 1
            racing = [s for s in stacks if s and s is not allocation]
            deciding = [f for f in map(deciding_frame, racing) if f]
            own = [f for f in deciding if f["file"].startswith(source)]
            allocator = deciding_frame(allocation) if allocation else None
            library_block = allocator is not None and not allocator["file"].startswith(source)
            if own and len(own) == len(deciding) and not library_block:
                project.append((name, kind, [f"{f['function']} {f['file']}" for f in own]))
            elif own:
                for f in own:
                    boundary[os.path.relpath(f["file"], source)][f["function"]] += 1
            else:
                libraries = {os.path.basename(f["module"].rsplit("+", 1)[0]) for f in deciding}
                by_library[", ".join(sorted(libraries)) or "unknown"] += 1
    total = sum(kinds.values())
    print(f"{total} ThreadSanitizer reports in {len(files)} process logs")
    for kind, n in kinds.most_common():
        print(f"  {n:6d}  {kind}")
    print(f"the project's (every stack's first own frame in {source}): {len(project)}")
    for name, kind, frames in project:
        print(f"  {name}: {kind}")
        for frame in frames:
            print(f"      {frame}")
    by_file = sorted(boundary.items(), key=lambda item: -sum(item[1].values()))
    print(f"at the boundary with an uninstrumented library: "
          f"{sum(sum(f.values()) for _, f in by_file)}, by the project's file (its most frequent "
          "functions)")
    for file, functions in by_file:
        top = [f.split("(")[0] for f, _ in functions.most_common(2)]
        print(f"  {sum(functions.values()):6d}  {file}: {'; '.join(top)}")
    print(f"in system libraries only: {sum(by_library.values())}")
    for libraries, n in by_library.most_common():
        print(f"  {n:6d}  {libraries}")
    sys.exit(1 if project else 0)


if __name__ == "__main__":
    main()
