#!/usr/bin/env python3
"""Regenerate (or, with --check, verify) the example outputs quoted in README.md.

An example in the README is a fenced block right after a marker line

    <!-- example: COMMAND | keep: REGEX -->

COMMAND is run by the shell from the repository root, with `granfluid` standing for the binary
($GRANFLUID_BIN, default target/release/granfluid); the block is replaced by the lines of its
standard output that match REGEX (all lines when `| keep:` is absent). Only deterministic lines
belong in an example: wall times and rates are left out by the regex, so the same build and
seed give the same block on every machine.

    python3 scripts/readme-examples.py           # rewrite README.md in place (atomically)
    python3 scripts/readme-examples.py --check   # exit 1 and show the difference if stale

Some examples read results of `make campaign` (results/default/); run it first.
"""

import difflib
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")
MARKER = re.compile(r"^<!-- example: (?P<cmd>.*?)(?: \| keep: (?P<keep>.*?))? -->$")


def run(cmd: str, keep: str | None) -> list[str]:
    binary = os.environ.get("GRANFLUID_BIN", os.path.join(ROOT, "target/release/granfluid"))
    shell_cmd = re.sub(r"(?<![\w/.-])granfluid(?![\w/.-])", binary, cmd)
    out = subprocess.run(
        shell_cmd, shell=True, cwd=ROOT, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        sys.exit(f"readme-examples: `{cmd}` failed ({out.returncode}):\n{out.stderr}")
    lines = out.stdout.splitlines()
    if keep:
        lines = [l for l in lines if re.search(keep, l)]
    if not lines:
        sys.exit(f"readme-examples: `{cmd}` kept no line (keep: {keep!r})")
    return lines


def regenerate(text: str) -> tuple[str, int]:
    lines = text.split("\n")
    out, i, count = [], 0, 0
    while i < len(lines):
        line = lines[i]
        out.append(line)
        m = MARKER.match(line)
        i += 1
        if not m:
            continue
        if i >= len(lines) or not lines[i].startswith("```"):
            sys.exit(f"README.md:{i}: an example marker must be followed by a fenced block")
        out.append(lines[i])  # the opening fence, with its language
        end = i + 1
        while end < len(lines) and lines[end] != "```":
            end += 1
        if end == len(lines):
            sys.exit(f"README.md:{i + 1}: unclosed example block")
        out.extend(run(m["cmd"], m["keep"]))
        out.append("```")
        i = end + 1
        count += 1
    return "\n".join(out), count


def main() -> None:
    check = "--check" in sys.argv[1:]
    old = open(README, encoding="utf-8").read()
    new, count = regenerate(old)
    if check:
        if new != old:
            diff = difflib.unified_diff(
                old.splitlines(), new.splitlines(), "README.md", "regenerated", lineterm=""
            )
            print("\n".join(diff))
            sys.exit("readme-examples: README examples are stale; run scripts/readme-examples.py")
        print(f"readme-examples: {count} examples up to date")
        return
    tmp = README + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(new)
    os.replace(tmp, README)
    print(f"readme-examples: {count} examples regenerated")


if __name__ == "__main__":
    main()
