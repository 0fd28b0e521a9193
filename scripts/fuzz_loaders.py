#!/usr/bin/env python3
"""Fuzzes the robot loaders with atheris (coverage-guided, libFuzzer): every input must end in a loaded
model or a clean ValueError (ScenarioError is one) whose message names the file; anything else (another
exception type, a crash, a hang) is a finding, written as crash-* / timeout-* into --artifacts.

    python scripts/fuzz_loaders.py --runs 1000000            # the long run
    python scripts/fuzz_loaders.py --runs 3000 --seed 1      # the short run of the test suite
    python scripts/fuzz_loaders.py --replay out/fuzz/crash-*  # re-run findings

Targets, chosen by the input's first byte, each fed the rest of the input as a file:
  0  URDF file     -> ssvplan.RobotModel.from_urdf (C++: urdfdom, KDL, the chain conversion)
  1  description   -> ssvplan.load_robot (C++: toml++, the description loader; the KR6 URDF next to it)
  2  mesh file     -> ssvplan.fit_capsules.read_urdf_links (trimesh; STL, OBJ or DAE by the second byte)
  3  URDF file     -> ssvplan.fit_capsules.read_urdf_links (the Python URDF reader, primitives, origins)
  4  KR6 URDF with attribute values replaced by hostile ones / lines dropped -> RobotModel.from_urdf
  5  KR6 description with values replaced by hostile ones / lines dropped    -> ssvplan.load_robot
Targets 4 and 5 reach the C++ checks behind the parsers, which byte mutations rarely get past.
Seeds are the shipped robot files and small meshes; Python code of ssvplan.fit_capsules and trimesh's
STL/OBJ readers is instrumented for coverage, the C++ loaders are fuzzed without coverage feedback.
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

import atheris

with atheris.instrument_imports(
    include=["ssvplan.fit_capsules", "trimesh.exchange.stl", "trimesh.exchange.obj", "trimesh.exchange.dae"]
):
    import trimesh  # noqa: F401
    import trimesh.exchange.dae  # noqa: F401
    import trimesh.exchange.obj  # noqa: F401
    import trimesh.exchange.stl  # noqa: F401

    import ssvplan
    import ssvplan.fit_capsules as fit_capsules

logging.getLogger("trimesh").setLevel(logging.CRITICAL)  # trimesh logs every bad file with a traceback
# libFuzzer ends the process with exit(), past Python's own clean-up: the directory stays behind in
# $TMPDIR (the test suite points TMPDIR into its own temporary directory).
WORK = Path(tempfile.mkdtemp(prefix="ssvplan_fuzz_"))
KR6 = ssvplan.robot_data_dir() / "kr6r700sixx"
KR6_URDF_TEXT = KR6.with_suffix(".urdf").read_text()
KR6_TOML_TEXT = KR6.with_suffix(".toml").read_text()

MESH_URDF = """<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base_link"/>
  <link name="link_1"><collision><origin xyz="0 0 0.1" rpy="0 0.5 0"/>
    <geometry><mesh filename="{mesh}" scale="1 1 1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>
</robot>
"""

PRIMITIVE_URDF = """<?xml version="1.0"?>
<robot name="prims">
  <link name="base_link"><collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry></collision></link>
  <link name="link_1"><collision><origin xyz="0 0 0.1" rpy="0.3 0 0"/><geometry><box size="0.08 0.1 0.2"/></geometry></collision>
    <visual><geometry><sphere radius="0.05"/></geometry></visual></link>
  <link name="link_2"><visual><geometry><mesh filename="meshes/cube.stl" scale="1 2 1"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="2"/></joint>
  <joint name="j2" type="continuous"><parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.25" rpy="0 0 1"/><axis xyz="0 1 0"/></joint>
</robot>
"""


def _setup() -> None:
    shutil.copy(KR6.with_suffix(".urdf"), WORK / "kr6r700sixx.urdf")
    (WORK / "meshes").mkdir()
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    box.export(WORK / "meshes" / "cube.stl")


def seeds(directory: Path) -> None:
    """Writes the seed corpus: each seed is a target byte followed by a real file of that kind."""
    directory.mkdir(parents=True, exist_ok=True)
    data = ssvplan.robot_data_dir()
    out = []
    for urdf in sorted(data.glob("*.urdf")):
        out.append(b"\x00" + urdf.read_bytes())
        out.append(b"\x03" + urdf.read_bytes())
    out.append(b"\x03" + PRIMITIVE_URDF.encode())
    for toml in sorted(data.glob("*.toml")):
        text = toml.read_text().replace(f'urdf = "{toml.stem}.urdf"', 'urdf = "kr6r700sixx.urdf"')
        out.append(b"\x01" + text.encode())
    box = trimesh.creation.box(extents=(0.1, 0.2, 0.3))
    out.append(b"\x02\x00" + box.export(file_type="stl"))
    out.append(b"\x02\x00" + box.export(file_type="stl_ascii").encode())
    out.append(b"\x02\x01" + box.export(file_type="obj").encode())
    dae = box.export(file_type="dae")
    out.append(b"\x02\x02" + (dae if isinstance(dae, bytes) else dae.encode()))
    out += [bytes([4]) + bytes(range(i, i + 24)) for i in range(0, 200, 25)]
    out += [bytes([5]) + bytes(range(i, i + 24)) for i in range(0, 200, 25)]
    for i, seed in enumerate(out):
        (directory / f"seed_{i:03d}").write_bytes(seed)


HOSTILE_XML = [
    "nan",
    "inf",
    "-inf",
    "1e309",
    "-1e309",
    "-0",
    "0",
    "1e-320",
    "",
    " ",
    "abc",
    "1 2",
    "1 2 3 4",
    "0 0 0",
    "-1",
    "3.4e38",
    "99999999999999999999",
    "0x10",
    "1,2,3",
    "nan nan nan",
    "0 0 1e308",
    "\u00e9",
    "revolute",
    "fixed",
    "floating",
    "planar",
    "prismatic",
    "continuous",
    "base_link",
    "tool0",
]
HOSTILE_TOML = [
    "nan",
    "inf",
    "-inf",
    "-1.0",
    "0",
    "1e308",
    '"x"',
    '""',
    "[1, 2]",
    "[1, 2, 3, 4]",
    '[1, 2, "a"]',
    "[nan, 0, 0]",
    "[1e308, -1e308, 0]",
    "true",
    "[]",
    "{}",
    '"../nope.urdf"',
    '"/"',
    '"base_link"',
    '"tool0"',
    '"link_3"',
    '"flange"',
    '"__tool__"',
    "-0.0",
    "1e-320",
    '"L2"',
    "[[1, 2, 3]]",
]


def _structured(fdp: "atheris.FuzzedDataProvider", text: str, values: list, pattern: str) -> str:
    import re

    spans = [m.span(1) for m in re.finditer(pattern, text)]
    for _ in range(fdp.ConsumeIntInRange(1, 4)):
        action = fdp.ConsumeIntInRange(0, 9)
        lines = text.split("\n")
        if action == 0 and lines:  # drop a line
            del lines[fdp.ConsumeIntInRange(0, len(lines) - 1)]
            text = "\n".join(lines)
        elif action == 1 and lines:  # repeat a line
            i = fdp.ConsumeIntInRange(0, len(lines) - 1)
            lines.insert(i, lines[i])
            text = "\n".join(lines)
        elif spans:
            spans = [m.span(1) for m in re.finditer(pattern, text)]
            if not spans:
                break
            lo, hi = spans[fdp.ConsumeIntInRange(0, len(spans) - 1)]
            value = (
                values[fdp.ConsumeIntInRange(0, len(values) - 1)] if action < 8 else fdp.ConsumeUnicodeNoSurrogates(12)
            )
            text = text[:lo] + value + text[hi:]
    return text


def _expect_clean(error: ValueError, path: Path) -> None:
    """A clean error names the file it is about."""
    if str(path) not in str(error) and path.name not in str(error):
        raise AssertionError(f"ValueError does not name the file {path.name}: {error}") from error


def one_input(data: bytes) -> None:
    if len(data) < 2:
        return
    target, body = data[0] % 6, data[1:]
    if target == 0:
        path = WORK / "robot.urdf"
        path.write_bytes(body)
        try:
            ssvplan.RobotModel.from_urdf(path, "base_link", "tool0")
        except ValueError as error:
            _expect_clean(error, path)
    elif target == 1:
        path = WORK / "robot.toml"
        path.write_bytes(body)
        try:
            ssvplan.load_robot(path)
        except ValueError as error:
            _expect_clean(error, path)
    elif target == 2:
        suffix = (".stl", ".obj", ".dae")[body[0] % 3]
        mesh = WORK / f"mesh{suffix}"
        mesh.write_bytes(body[1:])
        urdf = WORK / "mesh_robot.urdf"
        urdf.write_text(MESH_URDF.format(mesh=mesh.name))
        try:
            fit_capsules.read_urdf_links(urdf)
        except ValueError as error:
            _expect_clean(error, mesh)
    elif target == 3:
        path = WORK / "prims.urdf"
        path.write_bytes(body)
        try:
            fit_capsules.read_urdf_links(path)
        except ValueError as error:
            _expect_clean(error, path)
    elif target == 4:
        fdp = atheris.FuzzedDataProvider(body)
        path = WORK / "structured.urdf"
        path.write_text(_structured(fdp, KR6_URDF_TEXT, HOSTILE_XML, r'="([^"]*)"'), encoding="utf-8")
        try:
            ssvplan.RobotModel.from_urdf(path, "base_link", "tool0")
        except ValueError as error:
            _expect_clean(error, path)
    else:
        fdp = atheris.FuzzedDataProvider(body)
        path = WORK / "structured.toml"
        path.write_text(
            _structured(fdp, KR6_TOML_TEXT, HOSTILE_TOML, r"(?m)^\w+ = (.*?)(?:\s+#.*)?$"), encoding="utf-8"
        )
        try:
            ssvplan.load_robot(path)
        except ValueError as error:
            _expect_clean(error, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1_000_000, help="inputs to run (default 10^6)")
    parser.add_argument("--seed", type=int, default=0, help="libFuzzer seed (0: from the clock)")
    parser.add_argument("--timeout", type=int, default=10, help="seconds one input may take before it is a hang")
    parser.add_argument("--max-len", type=int, default=8192, help="largest input in bytes")
    parser.add_argument("--artifacts", type=Path, default=Path("out/fuzz"), help="where findings are written")
    parser.add_argument("--corpus", type=Path, default=None, help="corpus directory (default: a fresh one)")
    parser.add_argument("--replay", type=Path, nargs="+", help="run these inputs (e.g. findings) once and stop")
    args = parser.parse_args(argv)
    _setup()
    if args.replay:
        for path in args.replay:
            one_input(path.read_bytes())
            print(f"{path}: clean")
        return 0
    corpus = args.corpus or WORK / "corpus"
    seeds(corpus)
    args.artifacts.mkdir(parents=True, exist_ok=True)
    libfuzzer = [
        sys.argv[0],
        str(corpus),
        f"-runs={args.runs}",
        f"-timeout={args.timeout}",
        f"-max_len={args.max_len}",
        f"-artifact_prefix={args.artifacts}{os.sep}",
        "-print_final_stats=1",
    ]
    if args.seed:
        libfuzzer.append(f"-seed={args.seed}")
    atheris.Setup(libfuzzer, one_input)
    atheris.Fuzz()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
