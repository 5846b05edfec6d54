#!/usr/bin/env python3
"""Soak: fuzzed configs through `flexloc validate` and `flexloc eval` (issue 14).

Every config is a mutation of one of configs/**/*.toml, drawn from the classes below. Each is
run through validate and eval with a wall-clock limit; the soak passes when no run ends by a
signal, prints std::bad_alloc, terminate or an uncaught-exception text, exits outside 0-3, is
silent for --timeout seconds (a hang), or exits 0 with a NaN J. A run that keeps reporting what it
does past --budget seconds is stopped and counted as slow. It prints a table per class, which docs/reliability.md
records.

    scripts/soak.py [--count N] [--seed S] [--jobs J] [--timeout SECONDS] [--budget SECONDS] [--flexloc PATH]
                    [--max-seconds S]

--max-seconds ends the soak early (no new config is started after S seconds); the table then
counts the configs that ran, and says so.
"""
import argparse
import collections
import concurrent.futures
import glob
import json
import os
import random
import re
import selectors
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

NUMBER = re.compile(r"^(\s*[A-Za-z_0-9]+\s*=\s*)(-?[0-9][0-9_.eE+-]*)(.*)$")
ASSIGNMENT = re.compile(r"^(\s*[A-Za-z_0-9]+\s*=\s*)(.+?)(\s*#.*)?$")

EXTREME_NUMBERS = ["0", "-1", "-0.0", "1e300", "-1e300", "1e-300", "5e-324", "4294967302", "2147483648",
                   "9223372036854775807", "-9223372036854775808", "nan", "inf", "-inf", "1e400", "0.5",
                   "1e9", "50000", "3.0000000001", "1e-12"]
WRONG_TYPES = ['"text"', '""', "true", "[]", "[1, 2, 3]", "{}", "{num = [1], den = [1, 1]}", "[[1]]",
               "1979-05-27", '{num = [0], den = [1]}', '["a"]']
WEIGHTS = ["-1", "0", "{num = [-10], den = [0.03, 1]}", "{num = [1], den = [1, 2, 1]}",
           "{num = [1], den = [1, -1]}", "{num = [1, 0, 0], den = [1, 1]}", "{num = [1e300], den = [1e-300, 1]}",
           "{num = [1], den = [0, 1]}", "{num = [1, 2, 3, 4, 5, 6, 7], den = [1, 2, 3, 4, 5, 6, 7, 8]}",
           "{num = [0], den = [1]}", "1e-300"]
SIZE_KEYS = {"elements_x": ["1000000000", "50000", "2147483647", "100000"],
             "elements_y": ["1000000000", "60000", "2147483647"],
             "elements": ["1000000000", "10000000", "2147483647"],
             "modes": ["200", "100000", "2147483647", "4294967306"],
             "patch_elements": ["1000000", "2147483647"],
             "patch_elements_x": ["1000000", "100000"],
             "grid_points": ["1000000", "1e6"],
             "max_iterations": ["2147483648", "0"]}
KEYWORDS = ["structure", "actuator", "disturbance", "weights", "controller", "optimizer", "constraints", "plugin"]


def mutate_number(lines, rng):
    spots = [i for i, l in enumerate(lines) if NUMBER.match(l)]
    if not spots:
        return None
    i = rng.choice(spots)
    m = NUMBER.match(lines[i])
    lines[i] = m.group(1) + rng.choice(EXTREME_NUMBERS) + m.group(3)
    return lines


def mutate_type(lines, rng):
    spots = [i for i, l in enumerate(lines) if ASSIGNMENT.match(l) and not l.lstrip().startswith("#")]
    if not spots:
        return None
    i = rng.choice(spots)
    m = ASSIGNMENT.match(lines[i])
    lines[i] = m.group(1) + rng.choice(WRONG_TYPES)
    return lines


def delete_lines(lines, rng):
    for _ in range(rng.randint(1, 4)):
        if lines:
            del lines[rng.randrange(len(lines))]
    return lines


def shuffle_sections(lines, rng):
    # Duplicate, drop or repeat whole [section] / [[array]] blocks (2000 actuators included).
    blocks, current = [], []
    for l in lines:
        if l.startswith("[") and current:
            blocks.append(current)
            current = []
        current.append(l)
    blocks.append(current)
    choice = rng.random()
    k = rng.randrange(len(blocks))
    if choice < 0.3:
        del blocks[k]
    elif choice < 0.6:
        blocks.insert(k, list(blocks[k]))
    elif choice < 0.8:
        arrays = [b for b in blocks if b and b[0].startswith("[[actuator]]")]
        if arrays:
            blocks.extend([list(arrays[0]) for _ in range(rng.choice([2, 20, 200, 2000]))])
    else:
        rng.shuffle(blocks)
    return [l for b in blocks for l in b]


def weights(lines, rng):
    spots = [i for i, l in enumerate(lines) if re.match(r"^\s*(error|control|sensor_noise|weight)\s*=", l)]
    if not spots:
        return None
    i = rng.choice(spots)
    key = lines[i].split("=")[0]
    lines[i] = key + "= " + rng.choice(WEIGHTS)
    return lines


def size_bomb(lines, rng):
    spots = [i for i, l in enumerate(lines) if l.split("=")[0].strip() in SIZE_KEYS]
    if not spots:
        return None
    i = rng.choice(spots)
    key = lines[i].split("=")[0].strip()
    lines[i] = f"{key} = {rng.choice(SIZE_KEYS[key])}"
    return lines


def unknown_keys(lines, rng):
    i = rng.randrange(len(lines) + 1)
    key = rng.choice(["alpah", "plugin", "modes", "x", "position", "weight", "actuator", "zz", "type"])
    lines.insert(i, f"{key} = {rng.choice(EXTREME_NUMBERS + WRONG_TYPES)}")
    return lines


def byte_noise(text, rng):
    data = bytearray(text.encode())
    for _ in range(rng.randint(1, 20)):
        op = rng.random()
        pos = rng.randrange(len(data) + 1)
        if op < 0.4 and data:
            data[min(pos, len(data) - 1)] = rng.randrange(256)
        elif op < 0.7:
            data[pos:pos] = bytes([rng.randrange(256)])
        elif data:
            del data[min(pos, len(data) - 1)]
    if rng.random() < 0.2:
        data = data[: rng.randrange(len(data) + 1)]  # truncated file
    return bytes(data)


def structural_tokens(text, rng):
    data = text
    for _ in range(rng.randint(1, 5)):
        pos = rng.randrange(len(data) + 1)
        data = data[:pos] + rng.choice(["[", "]", "[[", "]]", "=", '"', "{", "}", ",", "\n", ".", "[" + rng.choice(KEYWORDS) + "]",
                                        "[[" + rng.choice(KEYWORDS) + "]]", "\\u0000", "'''", '"""']) + data[pos:]
    return data.encode()


LINE_CLASSES = {
    "extreme numbers": mutate_number,
    "wrong value types": mutate_type,
    "deleted lines": delete_lines,
    "sections dropped/duplicated/reordered, many actuators": shuffle_sections,
    "bad weights": weights,
    "size bombs": size_bomb,
    "unknown or misplaced keys": unknown_keys,
}
BYTE_CLASSES = {"random byte edits, truncation": byte_noise, "TOML structure tokens": structural_tokens}
CLASSES = list(LINE_CLASSES) + list(BYTE_CLASSES)


def make_config(rng, seeds):
    source = rng.choice(seeds)
    text = open(source, encoding="utf-8").read()
    cls = rng.choice(CLASSES)
    if cls in LINE_CLASSES:
        for _ in range(5):
            mutated = LINE_CLASSES[cls](text.splitlines(), rng)
            if mutated is not None:
                return cls, source, ("\n".join(mutated) + "\n").encode()
        return cls, source, text.encode()
    return cls, source, BYTE_CLASSES[cls](text, rng)


SUSPICIOUS = ["bad_alloc", "terminate called", "Segmentation", "Bus error", "Aborted", "core dumped",
              "what():", "AddressSanitizer", "stoll", "stoi", "stod"]


def run(flexloc, command, path, timeout, budget, out_dir):
    """Runs one command. A "hang" is a run silent (nothing on stdout or stderr) for `timeout`
    seconds: the single-case commands report a stage that runs for 5 s, every 5 s, so a slow but
    working model is never silent that long. A run that keeps reporting past `budget` seconds is
    stopped and counted as "slow" (long legitimate work, shown to the user), not as a failure."""
    start = time.monotonic()
    p = subprocess.Popen([flexloc, command, path, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         cwd=out_dir)
    chunks = {p.stdout: [], p.stderr: []}
    last_output = start
    with selectors.DefaultSelector() as sel:
        for f in chunks:
            sel.register(f, selectors.EVENT_READ)
        open_pipes = len(chunks)
        while open_pipes:
            now = time.monotonic()
            if now - last_output > timeout or now - start > budget:
                p.kill()
                p.wait()
                err = b"".join(chunks[p.stderr]).decode(errors="replace")
                return ("hang" if now - last_output > timeout else "slow"), now - start, err
            for key, _ in sel.select(timeout=0.2):
                data = os.read(key.fd, 65536)
                if not data:
                    sel.unregister(key.fileobj)
                    open_pipes -= 1
                else:
                    chunks[key.fileobj].append(data)
                    last_output = time.monotonic()
    p.wait()
    p.stdout = b"".join(chunks[p.stdout])
    p.stderr = b"".join(chunks[p.stderr])
    elapsed = time.monotonic() - start
    err = p.stderr.decode(errors="replace")
    if p.returncode < 0:
        return f"signal {-p.returncode}", elapsed, err
    if p.returncode not in (0, 1, 2, 3):
        return f"exit {p.returncode}", elapsed, err
    for s in SUSPICIOUS:
        if s in err:
            return f"'{s}' in stderr", elapsed, err
    if p.returncode != 0 and not err.strip().startswith("flexloc:"):
        return "failure without a flexloc message", elapsed, err
    if command == "eval" and p.returncode == 0:
        try:
            j = json.loads(p.stdout)
            if not isinstance(j.get("J"), (int, float)) or j["J"] != j["J"]:
                return "exit 0 with a non-numeric or NaN J", elapsed, p.stdout.decode(errors="replace")
        except ValueError:
            return "exit 0 without JSON", elapsed, p.stdout.decode(errors="replace")
    return f"ok:{p.returncode}", elapsed, err


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=10.0, help="a run silent this long is a hang (default 10 s)")
    parser.add_argument("--budget", type=float, default=20.0,
                        help="a run still reporting progress after this long is stopped and counted as slow (default 20 s)")
    parser.add_argument("--flexloc", default=os.path.join(ROOT, "build", "bin", "flexloc"))
    parser.add_argument("--keep", default="", help="directory for the configs of failed runs")
    parser.add_argument("--max-seconds", type=float, default=0.0, help="start no config after this many seconds (0: no limit)")
    args = parser.parse_args()
    seeds = sorted(glob.glob(os.path.join(ROOT, "configs", "**", "*.toml"), recursive=True))
    rng = random.Random(args.seed)
    work = tempfile.mkdtemp(prefix="flexloc-soak-")
    cases = []
    for k in range(args.count):
        cls, source, data = make_config(rng, seeds)
        path = os.path.join(work, f"{k:05d}.toml")
        with open(path, "wb") as f:
            f.write(data)
        cases.append((k, cls, source, path))

    t0 = time.monotonic()

    def one(case):
        k, cls, source, path = case
        if args.max_seconds > 0 and time.monotonic() - t0 > args.max_seconds:
            return k, cls, source, path, None
        return k, cls, source, path, [run(args.flexloc, c, path, args.timeout, args.budget, work) for c in ("validate", "eval")]

    table = collections.defaultdict(collections.Counter)
    failures = []
    slow = []
    slowest = 0.0
    ran = 0
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for done, (k, cls, source, path, results) in enumerate(pool.map(one, cases), 1):
            if results is None:
                continue
            ran += 1
            table[cls]["configs"] += 1
            for command, (verdict, elapsed, err) in zip(("validate", "eval"), results):
                slowest = max(slowest, elapsed)
                if verdict.startswith("ok:"):
                    table[cls][f"{command} exit {verdict[3:]}"] += 1
                elif verdict == "slow":
                    table[cls][f"{command} slow"] += 1
                    slow.append((k, cls, os.path.relpath(source, ROOT), command, err.strip()[-200:]))
                else:
                    table[cls][f"{command} FAILED"] += 1
                    failures.append((k, cls, os.path.relpath(source, ROOT), command, verdict, err.strip()[-300:]))
                    if args.keep:
                        os.makedirs(args.keep, exist_ok=True)
                        with open(path, "rb") as src, open(os.path.join(args.keep, os.path.basename(path)), "wb") as dst:
                            dst.write(src.read())
            if done % 500 == 0:
                print(f"soak: {done}/{args.count} configs, {len(failures)} failures, {time.monotonic() - t0:.0f} s",
                      file=sys.stderr, flush=True)
    columns = ["configs"] + [f"{c} exit {e}" for c in ("validate", "eval") for e in range(4)] + ["validate slow", "eval slow",
                                                                                   "validate FAILED", "eval FAILED"]
    print("| class | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    total = collections.Counter()
    for cls in CLASSES:
        total.update(table[cls])
        print(f"| {cls} | " + " | ".join(str(table[cls][c]) for c in columns) + " |")
    print("| **all** | " + " | ".join(str(total[c]) for c in columns) + " |")
    if ran < args.count:
        print(f"\nstopped by --max-seconds: {ran} of {args.count} configs ran")
    print(f"\nwall {time.monotonic() - t0:.0f} s, slowest single run {slowest:.2f} s, {len(failures)} failures")
    print(f"{len(slow)} runs stopped as slow after reporting progress for {args.budget:.0f} s")
    for f in slow[:40]:
        print("SLOW", *f, sep=" | ")
    for f in failures[:100]:
        print("FAIL", *f, sep=" | ")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
