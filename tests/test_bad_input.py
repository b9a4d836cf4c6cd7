"""Bad input, everywhere: every file kind and every command ends with one line on stderr and exit 2.

Never a traceback, never a hang, never a half-written output. Files: parts,
meshes, layouts, jobs, sweep ranges, MCAP logs; commands: plan, throw, validate, schema,
compile, run, inspect, report, sweep, and their argument values. Property-based
(hypothesis, derandomised): one wrong value anywhere in a valid file must be
reported in one line at its own file, line and field; whole files that are no
YAML, or too much of it, in one line saying so.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import os
import re
import select
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cell.limits import MAX_ERRORS, MAX_LOG_CHUNK_BYTES, MAX_MESH_BYTES, MAX_TEXT_CHARS
from tests import strategies as S
from conftest import PAPER_JOB, ROOT, cell_process, run_cli

FAST = dict(derandomize=True, deadline=None,
            suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large])
GOAL = ["--goal", "0", "0.4", "150", "0"]
FOLDER = {"part": "parts", "layout": "layouts", "job": "tasks", "ranges": "sweeps"}
SHIPPED = {"part": ROOT / "parts" / "block.yaml", "layout": ROOT / "layouts" / "paper_cell.yaml",
           "job": ROOT / "tasks" / "sort_three.yaml", "ranges": ROOT / "sweeps" / "liner_friction.yaml"}
VALID = {kind: yaml.safe_load(path.read_text()) for kind, path in SHIPPED.items()}
_n = itertools.count()


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A copy of the shipped parts, layouts and jobs, for bad files to sit among."""
    root = tmp_path_factory.mktemp("project")
    for folder in FOLDER.values():
        shutil.copytree(ROOT / folder, root / folder)
    return root


def fresh(project: Path, folder: str, suffix: str = ".yaml") -> Path:
    return project / folder / f"bad{next(_n)}{suffix}"


def one_line(code, err: str, *fragments: str) -> str:
    """The one error line of a command that failed on bad input (exit 2), checked for ``fragments``."""
    assert "Traceback" not in err, err
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].strip(), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def problem_line(argv: list[str], code, out: str, err: str) -> str:
    """The one problem line: on stderr, or for `cell validate` on stdout (its stderr names the bad file)."""
    if argv[0] != "validate":
        return one_line(code, err)
    one_line(code, err, "have problems", argv[-1])
    lines = out.splitlines()
    assert len(lines) == 1, out
    return lines[0]


def job_using(project: Path, *, part: Path | None = None, layout: Path | None = None) -> Path:
    """A job in tasks/ that sorts one block with the given part or layout (the rest shipped)."""
    job = copy.deepcopy(VALID["job"])
    if part is not None:
        job["parts"] = [f"../parts/{part.name}"]
    if layout is not None:
        job["layout"] = f"../layouts/{layout.name}"
    path = fresh(project, "tasks")
    path.write_text(S.dump(job)[0])
    return path


def commands(kind: str, path: Path, project: Path) -> list[list[str]]:
    """Every command that reads a file of ``kind``, reading ``path`` (directly or through a job)."""
    p, out = str(path), str(project / f"out{next(_n)}.mcap")
    if kind == "part":
        return [["validate", p], ["plan", *GOAL, "--part", p], ["throw", *GOAL, "--part", p, "--trials", "1"],
                ["compile", str(job_using(project, part=path))]]
    if kind == "layout":
        return [["validate", p], ["plan", *GOAL, "--cell", p], ["plan", "--ydot-window", "0", "0.4", "150", "--cell", p],
                ["compile", str(job_using(project, layout=path))], ["run", str(job_using(project, layout=path)), "-o", out]]
    if kind == "ranges":  # read before the job is compiled or a cluster started
        return [["sweep", str(project / "tasks" / "paper_throw.yaml"), "--samples", "1", "--ranges", p,
                 "-o", str(project / f"out{next(_n)}.jsonl")]]
    return [["validate", p], ["compile", p], ["run", p, "-o", out]]


def no_output_left(argv: list[str]) -> None:
    if "-o" in argv:
        assert not Path(argv[argv.index("-o") + 1]).exists(), "a failed command left its output"


# --------------------------------------------------------------------------- one wrong value in a valid file


def test_the_writer_of_the_tests_writes_valid_files(project, capsys):
    for kind in VALID:
        path = fresh(project, FOLDER[kind])
        path.write_text(S.dump(VALID[kind])[0])
        code, out, err = run_cli(capsys, "validate", str(path))
        assert code == 0, out + err


@pytest.mark.slow
@settings(max_examples=60, **FAST)
@given(data=st.data())
def test_one_wrong_value_anywhere_is_one_line_at_its_field(project, capsys, data):
    kind = data.draw(st.sampled_from(list(VALID)), label="kind")
    bad, path, what = data.draw(S.one_wrong_value(VALID[kind]), label="defect")
    text, lines = S.dump(bad)
    file = fresh(project, FOLDER[kind])
    file.write_text(text)
    argv = data.draw(st.sampled_from(commands(kind, file, project)), label="argv")
    code, out, err = run_cli(capsys, *argv)
    line = problem_line(argv, code, out, err)
    assert line.startswith(f"{file}:{S.line_of(lines, path)}:"), (line, what)
    assert f": {S.format_path(path)}: " in line, (line, what)
    if argv[0] != "validate" and kind == "part" and argv[0] == "compile":
        assert line.endswith(": parts[0])")  # the job that named the part, at the end of the same line
    no_output_left(argv)


# --------------------------------------------------------------------------- files that are not YAML, or too much of it


@settings(max_examples=50, **FAST)
@given(data=st.data(), case=S.limit_cases)
def test_files_beyond_the_limits_or_not_yaml_are_one_line(project, capsys, data, case):
    label, content, fragment = case
    kind = data.draw(st.sampled_from(list(VALID)), label="kind")
    file = fresh(project, FOLDER[kind])
    file.write_bytes(content)
    argv = data.draw(st.sampled_from(commands(kind, file, project)), label="argv")
    code, out, err = run_cli(capsys, *argv)
    line = problem_line(argv, code, out, err)
    assert line.startswith(f"{file}:") and fragment in line, (label, line)
    no_output_left(argv)


@pytest.mark.slow
@settings(max_examples=40, **FAST)
@given(data=st.data(), content=S.garbage)
def test_garbage_files_fail_cleanly(project, capsys, data, content):
    """Any bytes at all: exit 2, every line about the file, at most MAX_ERRORS + 1 of them, nothing written."""
    kind = data.draw(st.sampled_from(list(VALID)), label="kind")
    file = fresh(project, FOLDER[kind])
    file.write_bytes(content)
    argv = data.draw(st.sampled_from(commands(kind, file, project)), label="argv")
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and "Traceback" not in err, err
    lines = (out if argv[0] == "validate" else err).splitlines()
    assert 1 <= len(lines) <= MAX_ERRORS + 1
    assert all(line.startswith(f"{file}") and "\n" not in line for line in lines), lines
    no_output_left(argv)


def test_too_many_problems_are_counted_not_listed(project, capsys):
    file = fresh(project, "parts")
    file.write_text("".join(f"unknown_{i}: 1\n" for i in range(3 * MAX_ERRORS)))
    code, out, _ = run_cli(capsys, "validate", str(file))
    lines = out.splitlines()
    assert code == 2 and len(lines) == MAX_ERRORS + 1 and lines[-1].endswith(f"(the first {MAX_ERRORS} are listed)")


def test_a_fifo_or_a_device_is_refused_without_a_hang(project, capsys):
    fifo = project / "layouts" / f"fifo{next(_n)}.yaml"
    os.mkfifo(fifo)
    for argv in (["validate", str(fifo)], ["plan", *GOAL, "--cell", str(fifo)], ["compile", "/dev/zero"],
                 ["validate", "/dev/zero"], ["plan", *GOAL, "--part", "/dev/urandom"]):
        code, out, err = run_cli(capsys, *argv)
        problem_line(argv, code, out, err)
        assert "not a regular file" in out + err


# --------------------------------------------------------------------------- references between files


def _escapes(project: Path, referrer: Path) -> list[tuple[str, str]]:
    """(reference, what the error says) for references that must not be followed."""
    here = referrer.parent
    loop = here / f"loop{next(_n)}.yaml"
    os.symlink(loop.name, loop)  # a link to itself
    out = here / f"out{next(_n)}.yaml"
    os.symlink("/etc/hostname", out)  # a link out of the project
    return [("/etc/passwd", "absolute path"), ("../" * 40 + "etc/passwd", "inside the project folder"),
            (referrer.name, "itself"), (loop.name, "cannot resolve"), (out.name, "inside the project folder"),
            ("..", "is not a file"), ("sub/../..", "is not a file"), (".", "is not a file"), ("a\tb.yaml", "control characters"),
            ("a\0b.yaml", "control characters"), ("a" * 300 + ".yaml", "cannot look up"),
            ("x" * (MAX_TEXT_CHARS + 1), f"longer than {MAX_TEXT_CHARS}"), ("", "must not be empty"),
            ("missing.yaml", "not found")]


@pytest.mark.parametrize("field", [("layout",), ("parts", 0), ("fixture",), ("mesh",)])
def test_references_that_escape_loop_or_point_at_themselves(project, capsys, field):
    kind = {"layout": "job", "parts": "job", "fixture": "layout", "mesh": "part"}[field[0]]
    file = fresh(project, FOLDER[kind])
    at = {"fixture": ("fixtures", 0, "part"), "mesh": ("mesh", "file")}.get(field[0], field)
    for ref, says in _escapes(project, file):
        if kind == "part":  # a mesh must lie below its part file, not just in the project
            says = {"inside the project folder": "in the part file's folder", "is not a file": ""}.get(says, says)
        text, lines = S.dump(S.replaced(VALID[kind], at, ref))
        file.write_text(text)
        argv = ["validate", str(file)] if kind != "job" else ["compile", str(file)]
        code, out, err = run_cli(capsys, *argv)
        line = problem_line(argv, code, out, err)
        assert line.startswith(f"{file}:{S.line_of(lines, at)}:") and f"{S.format_path(at)}: " in line, line
        assert says in line, (ref, line)


# --------------------------------------------------------------------------- meshes


def _part_with_mesh(project: Path, mesh_file: str) -> tuple[Path, int]:
    file = fresh(project, "parts")
    text, lines = S.dump(S.replaced(VALID["part"], ("mesh", "file"), mesh_file))
    file.write_text(text)
    return file, S.line_of(lines, ("mesh", "file"))


@pytest.mark.slow
@settings(max_examples=40, **FAST)
@given(mesh=S.bad_mesh(), command=st.sampled_from(["validate", "plan"]))
def test_bad_meshes_are_one_line_at_the_mesh_file(project, capsys, mesh, command):
    kind, content = mesh
    name = f"m{next(_n)}.{kind}"
    (project / "parts" / "meshes" / name).write_bytes(content)
    file, line = _part_with_mesh(project, f"meshes/{name}")
    argv = ["validate", str(file)] if command == "validate" else ["plan", *GOAL, "--part", str(file)]
    code, out, err = run_cli(capsys, *argv)
    assert problem_line(argv, code, out, err).startswith(f"{file}:{line}:") and "mesh.file: " in out + err


def test_meshes_beyond_the_limits(project, capsys):
    meshes = project / "parts" / "meshes"
    big = meshes / f"big{next(_n)}.obj"
    with open(big, "wb") as f:  # sparse: refused by its size before anything is read
        f.truncate(MAX_MESH_BYTES + 1)
    many = meshes / f"many{next(_n)}.stl"
    many.write_bytes(S.binary_stl(100_001))  # 5 MB, a consistent binary STL header
    fifo = meshes / f"fifo{next(_n)}.obj"
    os.mkfifo(fifo)
    for mesh, says in [(big, "too large"), (many, "100001 faces"), (fifo, "is not a file")]:
        file, line = _part_with_mesh(project, f"meshes/{mesh.name}")
        code, out, err = run_cli(capsys, "validate", str(file))
        assert says in problem_line(["validate", str(file)], code, out, err), out


# --------------------------------------------------------------------------- command-line values


NOT_A_NUMBER = st.one_of(st.sampled_from(["nan", "NaN", "inf", "-inf", "+inf", "1e400", "-1e400", "1e7", "-2e6", "abc",
                                          "", " ", "0x10", "1e", "--", "1" * 5000, "1.2.3", "٣"]),
                         st.text(st.characters(blacklist_categories=("Nd",)), min_size=1, max_size=12))


def _is_good_number(text: str) -> bool:
    try:
        x = float(text)
    except ValueError:
        return False
    return math.isfinite(x) and abs(x) <= 1e6


@settings(max_examples=40, **FAST)
@given(data=st.data(), bad=NOT_A_NUMBER.filter(lambda t: not _is_good_number(t)))
def test_bad_numbers_on_the_command_line(capsys, data, bad):
    option, values = data.draw(st.sampled_from([("--goal", ["0", "0.4", "150", "0"]), ("--ydot-window", ["0", "0.4", "150"]),
                                                ("--tolerance", ["2.5", "0.1", "0.01"])]))
    values[data.draw(st.integers(0, len(values) - 1))] = bad
    argv = ["plan", option, *values] if option != "--tolerance" else ["throw", *GOAL, option, *values]
    code, _, err = run_cli(capsys, *argv)
    one_line(code, err)


@settings(max_examples=30, **FAST)
@given(data=st.data())
def test_bad_counts_seeds_and_choices_on_the_command_line(capsys, data):
    option, command, values = data.draw(st.sampled_from([
        ("--starts", ["plan", *GOAL, "--method", "sqp"], ["0", "-1", "1001", "1.5", "1e3", "x", "9" * 30]),
        ("--trials", ["throw", *GOAL], ["0", "-3", "1001", "2.0", "ten", "9" * 5000]),
        ("--seed", ["plan", *GOAL, "--method", "sqp", "--starts", "1"], ["-1", "1.5", "x", str(2**63), "9" * 5000]),
        ("--seed", ["throw", *GOAL, "--trials", "1"], ["-5", "1e3", str(2**64)]),
        ("--seed", ["run"], ["-1", "0.5", str(2**63)]),
        ("--method", ["plan", *GOAL], ["cvx", "", "SQP"]),
        ("--objective", ["plan", *GOAL], ["minmax", "1"]),
        ("--kind", ["validate", str(SHIPPED["part"])], ["parts", "mesh"]),
    ]))
    argv = [*command, option, data.draw(st.sampled_from(values))]
    code, _, err = run_cli(capsys, *argv)
    one_line(code, err, option)


@pytest.mark.parametrize("argv, says", [
    (["plan"], "required"), (["plan", "--goal", "1", "2"], "expected 4"), (["frobnicate"], "invalid choice"),
    (["schema", "bogus"], "invalid choice"), (["plan", *GOAL, "--pose", "x" * 100_000], "no resting pose"),
    (["plan", *GOAL, "--pose", "flat\nsecond line"], "no resting pose"), (["plan", *GOAL, "--part", "a\0b"], "NUL"),
    (["report", "x.mcap", "-o", "\0"], "NUL"), (["compile", ""], "no file name"), (["compile", "/"], "folder"),
    (["plan", *GOAL, "--objective", "paper"], "--method sqp"), (["run", "-o"], "expected one argument"),
    (["plan", *GOAL, "--cell", str(SHIPPED["job"])], "layout: unknown key: this is a job file, not a layout file"),
    (["compile", str(SHIPPED["part"])], "resting_poses: unknown key: this is a part file"),
    (["run", str(ROOT / "tasks" / "paper_throw.yaml"), "-o", "/dev/null/x.mcap"], "/dev/null"),
    (["compile", "a" * 300 + ".yaml"], "cannot read"), (["plan", "--goal", "-1e6", "0", "0", "-inf"], "not a finite"),
])
def test_bad_arguments_are_one_line(capsys, argv, says):
    code, _, err = run_cli(capsys, *argv)
    one_line(code, err, says)


def test_negative_numbers_in_scientific_notation_are_values():
    from cell.cli import build_parser

    args = build_parser().parse_args(["plan", "--goal", "-1e-1", "0.4", "-2.5E2", "-1e0"])
    assert args.goal == [-0.1, 0.4, -250.0, -1.0]


# --------------------------------------------------------------------------- run logs


TOPICS = {  # what `cell inspect` and `cell report` read, as `cell run` writes it
    "/arm/state": ("cell.ArmState", {"part": "block", "order": 1, "throw": "production", "theta": 0.1, "theta_dot": 1.0,
                                     "tau": 2.0, "theta_ref": 0.1, "theta_dot_ref": 1.0, "tau_limit": 18.0,
                                     "tau_friction": 0.1, "phase": "motion"}),
    "/arm/grasp": ("cell.Grasp", {"part": "block", "order": 1, "throw": "production", "N_model": 0.3, "M_A_model": -0.001,
                                  "M_B_model": 0.001, "N_plant": 0.3, "M_A_plant": None, "M_B_plant": 0.001}),
    "/learning": ("cell.LearningTrial", {"order": 1, "part": "block", "trial": 1,
                                         "error_measured": {"position_mm": 1.0, "phi_deg": 0.1, "ydot_mps": 0.01},
                                         "error_true": {"position_mm": 1.1, "phi_deg": 0.1, "ydot_mps": 0.01}}),
    "/outcome": ("cell.PartOutcome", {"part": "block", "target": "pallet_A[0]", "success": True, "trials": 2,
                                      "final_error": {"position_mm": 1.2, "phi_deg": 0.3}, "collision": None,
                                      "reason": None, "order": 1}),
    "/summary": ("cell.RunSummary", {"job": "j", "parts": [], "success": True, "interrupted": False}),
}


def write_log(path: Path, payloads: dict[str, bytes] | None = None, finish: bool = True) -> Path:
    """A small log like `cell run` writes; ``payloads`` replaces a topic's message by raw bytes (any JSON or none)."""
    from mcap.writer import CompressionType, Writer

    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=256, compression=CompressionType.ZSTD)
        writer.start(profile="", library="cell-test")
        schema = writer.register_schema(name="any", encoding="jsonschema", data=b"{}")
        for k, (topic, (_, payload)) in enumerate(TOPICS.items()):
            channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
            data = (payloads or {}).get(topic, json.dumps(payload).encode())
            for i in range(3):
                writer.add_message(channel_id=channel, log_time=(k * 3 + i) * 10**7, publish_time=0, data=data, sequence=i)
        writer.add_metadata("run", {"job": "j", "seed": "0", "capture": "ideal"})
        writer.add_metadata("timing", {"total_s": "1.5"})
        if finish:
            writer.finish()
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("logs")


def check_log_command(capsys, command: str, log: Path, logs: Path) -> int:
    """`cell inspect LOG` or `cell report LOG -o DIR`: exit 0, or exit 2 in one line naming the log and no DIR."""
    out_dir = logs / f"figs{next(_n)}"
    argv = ["inspect", str(log)] if command == "inspect" else ["report", str(log), "-o", str(out_dir)]
    code, _, err = run_cli(capsys, *argv)
    assert "Traceback" not in err and code in (0, 2), err
    if code == 2:
        one_line(code, err, str(log))
        assert not out_dir.exists(), "a report that failed left its folder"
    elif command == "report":
        assert sorted(p.name for p in out_dir.iterdir()) == sorted(["arm.png", "learning.png", "grasp.png", "flights.png", "timeline.png"])
    return code


@pytest.mark.slow
def test_the_tests_log_is_a_good_one(logs, capsys):
    log = write_log(logs / "good.mcap")
    assert check_log_command(capsys, "inspect", log, logs) == 0
    assert check_log_command(capsys, "report", log, logs) == 0
    unfinished = write_log(logs / "unfinished.mcap", finish=False)
    assert check_log_command(capsys, "inspect", unfinished, logs) == 0


@settings(max_examples=40, **FAST)
@given(content=st.one_of(st.binary(max_size=600), st.binary(max_size=600).map(lambda b: b"\x89MCAP0\r\n" + b),
                         st.binary(max_size=600).map(lambda b: b"\x89MCAP0\r\n" + b + b"\x89MCAP0\r\n")),
       command=st.sampled_from(["inspect", "report"]))
def test_garbage_logs_are_one_line(logs, capsys, content, command):
    log = logs / f"garbage{next(_n)}.mcap"
    log.write_bytes(content)
    out_dir = logs / f"figs{next(_n)}"
    argv = ["inspect", str(log)] if command == "inspect" else ["report", str(log), "-o", str(out_dir)]
    code, _, err = run_cli(capsys, *argv)
    one_line(code, err, str(log))
    assert not out_dir.exists()


@settings(max_examples=40, **FAST)
@given(data=st.data(), command=st.sampled_from(["inspect", "inspect", "inspect", "report"]))
def test_damaged_logs_read_or_fail_in_one_line(logs, capsys, data, command):
    """A good log cut short, with bytes flipped or spliced: readable as far as it goes, or one line; never a crash."""
    good = bytearray(write_log(logs / f"base{next(_n)}.mcap").read_bytes())
    how = data.draw(st.sampled_from(["cut", "flip", "splice"]))
    if how == "cut":
        damaged = good[:data.draw(st.integers(0, len(good) - 1))]
    elif how == "flip":
        damaged = good
        for at in data.draw(st.lists(st.integers(0, len(good) - 1), min_size=1, max_size=8)):
            damaged[at] ^= data.draw(st.integers(1, 255))
    else:
        at = data.draw(st.integers(0, len(good)))
        damaged = good[:at] + data.draw(st.binary(min_size=1, max_size=64)) + good[at:]
    log = logs / f"damaged{next(_n)}.mcap"
    log.write_bytes(bytes(damaged))
    check_log_command(capsys, command, log, logs)


BAD_JSON = [b"", b"null", b"[]", b"42", b'"text"', b"{", b"NaN", b'{"x": NaN}', b'{"x": Infinity}', b'{"x": 1e400}',
            b'"\\ud800"', b'{"part": "\\udfff"}', b"\xff\xfe", b"[" * 5000]


@st.composite
def odd_payloads(draw) -> tuple[str, bytes]:
    """(topic, payload) where the payload is not what `cell run` writes there."""
    topic = draw(st.sampled_from(list(TOPICS)))
    payload = copy.deepcopy(TOPICS[topic][1])
    if draw(st.booleans()):
        return topic, draw(st.sampled_from(BAD_JSON))
    key = draw(st.sampled_from(sorted(payload)))
    if draw(st.booleans()):
        del payload[key]
    else:
        payload[key] = draw(st.sampled_from([None, "x", True, [], {}, 1e308, -1e308, 2**70, "\u2603" * 50]))
    return topic, json.dumps(payload).encode()


@settings(max_examples=40, **FAST)
@given(odd=odd_payloads(), finish=st.booleans())
def test_inspect_messages_that_are_not_what_a_run_writes(logs, capsys, odd, finish):
    """A well-formed log whose JSON is not what `cell run` writes: one line naming the topic, or read as far as it is."""
    log = write_log(logs / f"odd{next(_n)}.mcap", dict([odd]), finish=finish)
    check_log_command(capsys, "inspect", log, logs)


@pytest.mark.slow
@settings(max_examples=8, **FAST)  # each report that succeeds draws four figures (~1 s)
@given(odd=odd_payloads())
def test_report_messages_that_are_not_what_a_run_writes(logs, capsys, odd):
    log = write_log(logs / f"odd{next(_n)}.mcap", dict([odd]))
    check_log_command(capsys, "report", log, logs)


def _chunk_log(path: Path, data: bytes, uncompressed_size: int) -> Path:
    """An unfinished log with one zstd chunk of ``data`` whose header says ``uncompressed_size``."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, Header

    builder = RecordBuilder()
    Header(profile="", library="bomb").write(builder)
    Chunk(compression="zstd", data=data, message_start_time=0, message_end_time=0,
          uncompressed_crc=0, uncompressed_size=uncompressed_size).write(builder)
    path.write_bytes(b"\x89MCAP0\r\n" + builder.end())
    return path


def _zstd_frame_claiming(size: int) -> bytes:
    """A zstd frame that says it holds ``size`` bytes (8-byte content size) and holds one RLE block of ten zeros."""
    return b"\x28\xb5\x2f\xfd" + b"\xe0" + size.to_bytes(8, "little") + b"\x53\x00\x00\x00"


def test_decompression_bombs_are_refused(logs, capsys):
    import zstandard

    assert zstandard.frame_content_size(_zstd_frame_claiming(2**40)) == 2**40
    for log, says in [(_chunk_log(logs / "bomb1.mcap", _zstd_frame_claiming(2**40), 10), "claims"),
                      (_chunk_log(logs / "bomb2.mcap", _zstd_frame_claiming(10), MAX_LOG_CHUNK_BYTES + 1), "decompressed")]:
        for command in ("inspect", "report"):
            argv = ["inspect", str(log)] if command == "inspect" else ["report", str(log), "-o", str(logs / "nope")]
            code, _, err = run_cli(capsys, *argv)
            one_line(code, err, str(log), says)
    assert not (logs / "nope").exists()


def test_logs_that_are_not_files(logs, capsys):
    fifo = logs / "fifo.mcap"
    os.mkfifo(fifo)
    for path, says in [(fifo, "not a regular file"), (logs, "folder"), (Path("/dev/null"), "not a regular file"),
                       (logs / "none.mcap", "not found")]:
        code, _, err = run_cli(capsys, "inspect", str(path))
        one_line(code, err, str(path), says)


def test_report_never_leaves_a_partial_folder(logs, capsys):
    good = write_log(logs / "good2.mcap")
    empty = logs / f"empty{next(_n)}"
    empty.mkdir()
    bad = logs / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\0" * 100)
    code, _, err = run_cli(capsys, "report", str(bad), "-o", str(empty))
    one_line(code, err, str(bad))
    assert list(empty.iterdir()) == []  # an existing folder is left as it was
    afile = logs / "afile"
    afile.write_text("x")
    code, _, err = run_cli(capsys, "report", str(good), "-o", str(afile))
    one_line(code, err, "not a folder")
    code, _, err = run_cli(capsys, "report", str(good), "-o", str(logs / ("d" * 300)))
    one_line(code, err, "d" * 300)
    no_run = write_log(logs / "no_arm.mcap", {"/arm/state": b'{"order": "one"}'})
    code, _, err = run_cli(capsys, "report", str(no_run), "-o", str(logs / "nope2"))
    one_line(code, err, "/arm/state", "'order' must be a whole number")
    assert not (logs / "nope2").exists() and not [p for p in logs.iterdir() if p.name.startswith(".nope")]


# --------------------------------------------------------------------------- the real process


@pytest.mark.slow
def test_the_process_prints_one_line_and_exits_2(project, logs):
    """No traceback in a real process either (the in-process tests above cover every case; these are the classics)."""
    deep = fresh(project, "parts")
    deep.write_text(S.nested(10_000, "flow-list"))
    garbage = logs / "proc.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 8)
    bad_job = fresh(project, "tasks")
    bad_job.write_bytes(b"name: \xff\n")
    out, figs = project / "never.mcap", logs / "never"
    for argv, says in [(["plan", *GOAL, "--part", str(deep)], "nested more than"),
                       (["plan", "--goal", "nan", "1", "2", "3"], "not a finite number"),
                       (["report", str(garbage), "-o", str(figs)], "not a readable MCAP log"),
                       (["run", str(bad_job), "-o", str(out)], "not UTF-8")]:
        proc = cell_process(*argv, cwd=project)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.splitlines()) == 1 and says in proc.stderr, proc.stderr
    assert not out.exists() and not figs.exists()


@pytest.mark.slow
def test_the_entry_point_too(project):
    proc = cell_process("compile", "/dev/zero", script=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not a regular file" in proc.stderr


# =========================================================================== second pass (issue 17)
# --------------------------------------------------------------------------- limits before work


@pytest.mark.parametrize("kind, at, value, says", [
    ("layout", ("plant", "settle_ms"), 1e6, "a trial would take up to 2,009,200 plant steps"),
    ("layout", ("plant", "settle_ms"), 1e9, "plant steps"),
    ("layout", ("plant", "time_step_ms"), 1e-9, "plant steps"),
    ("layout", ("landing", "settle_ms"), 1e9, "plant steps"),
    ("layout", ("plant", "camera", "window_end_ms"), 1e6, "plant steps"),
    ("layout", ("plant", "stoppers", "outer_clearance_mm"), 1e5, "loading a part would take up to 806,770 plant steps"),
    ("layout", ("plant", "solver_iterations"), 10**12, "must be <= 1000"),
    ("layout", ("arm", "plate", "length_mm"), 1e7, "lengths in a workcell are at most 100000 mm"),
    ("layout", ("arm", "theta_dot_max_deg_s"), 1e9, "at most 100 m/s"),
    ("layout", ("gravity_mps2",), 1e9, "must be <= 100"),
    ("layout", ("plant", "camera", "window_end_ms"), 5.0, "must be > window_start_ms (10)"),
    ("layout", ("landing", "position_tolerance_mm"), 1e9, "at most 100000 mm"),
    ("layout", ("landing", "angle_tolerance_deg"), 1e9, "must be <= 180"),
    ("part", ("markers", 0, "position_mm", 0), 1e6, "at most 100000 mm"),
])
def test_sizes_durations_and_counts_beyond_what_the_cell_can_do(project, capsys, kind, at, value, says):
    """Refused when the file is read — before anything is allocated, meshed or simulated — at its key."""
    file = fresh(project, FOLDER[kind])
    text, lines = S.dump(S.replaced(VALID[kind], at, value))
    file.write_text(text)
    for argv in (["validate", str(file)], ["run", str(job_using(project, **{kind: file})), "-o", str(project / "no.mcap")]):
        code, out, err = run_cli(capsys, *argv)
        line = problem_line(argv, code, out, err)
        assert line.startswith(f"{file}:{S.line_of(lines, at)}:") and f": {S.format_path(at)}: " in line and says in line, line
        no_output_left(argv)


def test_loading_steps_name_the_key_that_makes_a_loading_too_long():
    """Steps per loading = the carrier's path bound / its speed + press + settling, over the time step: the paper
    cell's loading fits; a slow carrier, a long settling or a stopper far out is refused at its key."""
    from cell.task.files.schema_plant import Plant, loading_steps_problem

    def problem(**loading):
        stoppers = loading.pop("stoppers", {})
        plant = Plant.model_validate({"loading": loading, "stoppers": stoppers})
        return loading_steps_problem(plant, belt_end_from_pivot_mm=450.0, plate_length_mm=400.0, stopper_height_mm=2.0)

    assert problem() is None
    assert problem(carrier_speed_mm_s=1e-3)[0] == ("plant", "loading", "carrier_speed_mm_s")
    assert problem(settle_ms=1e9)[0] == ("plant", "loading", "settle_ms")
    at, says = problem(stoppers={"outer_clearance_mm": 1e5})
    assert at == ("plant", "stoppers", "outer_clearance_mm") and "plant steps" in says and "at most 100,000" in says


def test_trial_steps_name_the_duration_that_makes_a_trial_too_long():
    """Steps per trial = its longest duration / the time step, against MAX_TRIAL_STEPS; and the bounds the limit
    assumes are the planner's and the model's own."""
    from cell.limits import IDEAL_LANDING_S, LONGEST_FLIGHT_S, LONGEST_MOTION_S, MAX_TRIAL_STEPS
    from cell.model.nominal import ThrowModel
    from cell.plan import ConvexOptions, NLPOptions
    from cell.run.orchestrate import IDEAL_SETTLE_S
    from cell.task.files.schema_plant import Plant, trial_steps_problem

    assert LONGEST_MOTION_S == max(ConvexOptions().spline_segments) * NLPOptions().dt_max
    assert LONGEST_FLIGHT_S == ThrowModel.__dataclass_fields__["flight_time_max"].default
    assert IDEAL_LANDING_S == IDEAL_SETTLE_S
    longest = 50e-3 + LONGEST_MOTION_S + LONGEST_FLIGHT_S + 0.6  # the paper cell's, landing included
    assert trial_steps_problem(Plant(), 600.0) is None and longest / 0.5e-3 < MAX_TRIAL_STEPS
    finest = longest / MAX_TRIAL_STEPS * 1e3  # ms: the smallest step the paper cell's trials fit in
    step = lambda ms: Plant.model_construct(time_step_ms=ms)  # noqa: E731 (the camera's own rule aside)
    assert trial_steps_problem(step(finest * 1.001), 600.0) is None
    assert trial_steps_problem(step(finest * 0.999), 600.0)[0] == ("plant", "time_step_ms")
    assert trial_steps_problem(Plant(settle_ms=1e5), 600.0)[0] == ("plant", "settle_ms")
    assert trial_steps_problem(Plant(), 1e6)[0] == ("landing", "settle_ms")
    assert trial_steps_problem(Plant(), None) is None  # an ideal capture does not simulate the landing's settle


def test_counts_and_addresses_on_the_command_line_are_checked_before_any_work(capsys, tmp_path):
    out = tmp_path / "none.jsonl"
    for argv, says in [(["--samples", "1000000000"], "must be from 1 to 100000"), (["--workers", "1000000"], "--workers"),
                       (["--scheduler", ""], "empty address (leave --scheduler out for a local cluster)"),
                       (["--scheduler", "garbage"], "no port"), (["--scheduler", "tls://127.0.0.1:8786"], "only tcp://"),
                       (["--scheduler", "inproc://x"], "only tcp://"), (["--scheduler", "tcp://[::1"], "brackets"),
                       (["--scheduler", "tcp://h:99999"], "from 1 to 65535"), (["--scheduler", "tcp://a b:1"], "spaces")]:
        code, _, err = run_cli(capsys, "sweep", str(SHIPPED["job"]), "-o", str(out), *argv)
        one_line(code, err, says)
        assert not out.exists()


def _listener(answer: bytes | None):
    """A local TCP listener that accepts and answers ``answer`` (None: never answers); (server, its address)."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    held: list = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            if answer is None:
                held.append(conn)
            else:
                conn.sendall(answer)
                conn.close()
    threading.Thread(target=serve, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


def test_a_scheduler_that_does_not_answer_as_one_is_said_so_in_bounded_time():
    """The probe reads a Dask scheduler's handshake before Dask does: a silent listener, one that answers HTTP,
    a closed port — each one line, within the probe's timeout, without Dask's reader believing a 3 EiB length."""
    import socket

    from cell.sweep.scheduler import probe
    from cell.task.files.errors import CellInputError

    (silent, silent_at), (http, http_at) = _listener(None), _listener(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()
    for address, says in [(silent_at, "sent no Dask handshake within 1 s"), (http_at, "not a Dask scheduler's handshake"),
                          (f"tcp://127.0.0.1:{port}", "no Dask scheduler there")]:
        with pytest.raises(CellInputError, match=re.escape(says)):
            probe(address, timeout_s=1.0)
    silent.close()
    http.close()


def test_sweep_ranges_obey_the_rules_of_the_file_they_perturb(project, capsys):
    """A range is applied to the job's layout at both its ends and checked by the layout's own schema, before the
    compile or a cluster: the stoppers 998 mm below the plate, an outlier probability the layout refuses."""
    from cell.sim.settings import plant_spec
    from cell.sweep.ranges import LAYOUT_KEYS, applied, perturbed
    from cell.task import load_layout
    from cell.task.files.schema import LayoutFile

    ranges = fresh(project, "sweeps")
    ranges.write_text("ranges:\n  stopper_height_offset_mm: -998\n  camera_outlier_probability: {low: 0, high: 0.9}\n")
    out = project / f"o{next(_n)}.jsonl"
    code, _, err = run_cli(capsys, "sweep", str(SHIPPED["job"]), "--ranges", str(ranges), "--samples", "1", "-o", str(out))
    lines = err.splitlines()
    assert code == 2 and len(lines) == 2 and "Traceback" not in err and not out.exists(), err
    assert lines[0].startswith(f"{ranges}:2:3: ranges.stopper_height_offset_mm: -998: arm.stoppers.height_mm of ")
    assert lines[0].endswith("must be >= 0 (got -996.0)")
    assert lines[1].startswith(f"{ranges}:3:") and "plant.camera.outlier_probability" in lines[1] and "< 0.5" in lines[1]
    # the layout key each parameter names is the one perturbed() changes in the plant
    layout = load_layout()
    spec, data = plant_spec(layout), layout.data.model_dump()
    for name in LAYOUT_KEYS:
        value = {"stopper_height_offset_mm": 0.25}.get(name, 0.3 if "probability" in name or "noise" in name else 0.8)
        want, _ = perturbed(spec, {"friction": 0.8}, {name: value})
        got = plant_spec(dataclasses.replace(layout, data=LayoutFile.model_validate(applied(data, name, value))))
        if name != "landing_friction_factor":  # the liners' friction is not the plant's: checked in the contact below
            assert np.allclose(_numbers(got), _numbers(want), rtol=1e-12, atol=1e-15), name
        else:
            assert got == spec and perturbed(spec, {"friction": 0.8}, {name: value})[1]["friction"] == pytest.approx(0.64)


def _numbers(spec) -> list[float]:
    out = []
    for f in dataclasses.fields(spec):
        v = getattr(spec, f.name)
        out += _numbers(v) if dataclasses.is_dataclass(v) else ([float(v)] if isinstance(v, (int, float)) and v is not None else [])
    return out


# --------------------------------------------------------------------------- meshes: counts from the header, one body


def test_mesh_counts_come_from_the_header_before_trimesh_parses(project, capsys, monkeypatch):
    import struct

    import trimesh

    meshes = project / "parts" / "meshes"
    padded = meshes / f"padded{next(_n)}.ply"  # the face count past 4 KiB of comments, 2.4 M faces declared and there
    n = 2_400_000
    head = ("ply\nformat binary_little_endian 1.0\n" + "comment " + "x" * 5000 + "\nelement vertex 3\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {n}\nproperty list uchar int vertex_indices\nend_header\n")
    padded.write_bytes(head.encode() + struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2) * n)
    cut = meshes / f"cut{next(_n)}.stl"  # a binary STL cut short: its header's count does not fit its size
    cut.write_bytes(b"\0" * 80 + struct.pack("<I", 12) + b"\x01" * (50 * 12 - 7))
    monkeypatch.setattr(trimesh, "load_mesh", lambda *a, **k: pytest.fail("trimesh parsed a mesh the header refuses"))
    for mesh, says in [(padded, "has 2400000 faces (at most 100000"),
                       (cut, "is a binary STL whose header says 12 triangles (84 + 50 × 12 = 684 bytes), but the file has 677")]:
        file, line = _part_with_mesh(project, f"meshes/{mesh.name}")
        code, out, err = run_cli(capsys, "validate", str(file))
        got = problem_line(["validate", str(file)], code, out, err)
        assert got.startswith(f"{file}:{line}:") and says in got, got


def test_a_mesh_of_two_bodies_is_not_one_part(project, capsys):
    import trimesh

    a, b = trimesh.creation.box(extents=[30, 30, 30]), trimesh.creation.box(extents=[30, 30, 30])
    b.apply_translation([60, 0, 0])
    two = project / "parts" / "meshes" / f"two{next(_n)}.stl"
    trimesh.util.concatenate([a, b]).export(two)
    file, line = _part_with_mesh(project, f"meshes/{two.name}")
    code, out, err = run_cli(capsys, "validate", str(file))
    assert "is 2 separate bodies, not one" in problem_line(["validate", str(file)], code, out, err)


# --------------------------------------------------------------------------- plausibility: markers, the arm, --strict


def test_the_pose_fit_condition_number_has_its_closed_form():
    from cell.task.files.plausibility import pose_fit_condition

    for s, radius in [(0.01, 0.03), (0.03, 0.03), (0.05, 0.03)]:  # two markers at ±s: diag(2, 2, 2 s² / R²)
        q = np.array([[s, 0.0], [-s, 0.0]])
        assert pose_fit_condition(q, radius) == pytest.approx(max(1.0, (radius / s) ** 2))
    assert pose_fit_condition(np.array([[0.01, 0.02]] * 4), 0.03) == math.inf  # one point: no orientation


@pytest.mark.parametrize("markers, says", [
    ([[0, -15, 0]] * 4, "the camera cannot measure its orientation (the pose fit's condition number is infinite"),
    ([[0, -15, 0], [0.5, -15, 0], [0, -15, 0.5]], "condition number is"),
    ([[-25, -15, 10], [25, -15, 10], [25, -15, -10], [90000, -15, -10]], "markers[3].position_mm: the marker lies 89.97 m"),
])
def test_markers_must_lie_on_the_part_and_span_it(project, capsys, markers, says):
    data = S.replaced(VALID["part"], ("markers",), [{"name": f"m{i}", "position_mm": p} for i, p in enumerate(markers)])
    file = fresh(project, "parts")
    file.write_text(S.dump(data)[0])
    code, out, err = run_cli(capsys, "validate", str(file))
    assert says in problem_line(["validate", str(file)], code, out, err)
    # collinear markers still fix a planar pose: accepted
    line = [{"name": f"m{i}", "position_mm": [-25 + 10 * i, -15, 0]} for i in range(4)]
    file.write_text(S.dump(S.replaced(VALID["part"], ("markers",), line))[0])
    assert run_cli(capsys, "validate", str(file))[0] == 0


@pytest.mark.parametrize("kind, at, value, says", [
    ("part", ("mass_kg",), 30.0, "warning: the arm's 18 N·m cannot hold 30 kg at 0.1 m, its nearest throwing radius (29.4 N·m needed)"),
    ("part", ("mass_kg",), 1e-9, "warning: the plant cannot simulate a 1e-09 kg part on its 50 N/mm arm contacts"),
    ("part", ("mesh", "units"), "m", "warning: the part is 60 m long, 96.8× the arm's 620 mm plate: is it in the right units?"),
    ("layout", ("arm", "torque", "peak_Nm"), 1e-11, "warning: the arm's 1e-11 N·m spins its"),
    ("layout", ("landing", "position_tolerance_mm"), 1e4, "more than the 48 mm pockets are wide"),
    ("layout", ("plant", "part_error", "mass_factor"), 50.0, "warning: the plant's part has 50× the mass"),
])
def test_values_far_outside_what_the_arm_can_hold_or_throw_warn_and_strict_refuses(project, capsys, kind, at, value, says):
    data = S.replaced(VALID[kind], at, value)
    if at == ("mesh", "units"):
        data = {k: v for k, v in data.items() if k != "markers"}  # the block's markers are in mm
    file = fresh(project, FOLDER[kind])
    text, lines = S.dump(data)
    file.write_text(text)
    job = job_using(project, **{kind: file})
    code, out, err = run_cli(capsys, "validate", str(job))
    # a warning, not an error (the 60 m block also fits no pocket: that is the job's error, beside the warning)
    assert code == 0 and out.strip() == f"{job}: ok (job)" or at == ("mesh", "units") and code == 2, out + err
    warned = [w for w in err.splitlines() if says in w]
    assert warned and warned[0].startswith(f"{file}:{S.line_of(lines, at)}:") and "Traceback" not in err, err
    code, out, err = run_cli(capsys, "validate", "--strict", str(job))
    assert code == 2 and says in one_line(code, err)


# --------------------------------------------------------------------------- integrity: CRCs, exclusive outputs


def _flipped_inside_a_chunk(good: bytes) -> tuple[bytes, int]:
    """``good`` with one byte of its first chunk's compressed data flipped so that it still decompresses (the
    payloads change, the JSON stays JSON): what the chunk's CRC alone can tell. (bytes, chunk number)."""
    import io

    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    stream = io.BytesIO(good)
    for k, record in enumerate(r for r in StreamReader(stream, emit_chunks=True).records if isinstance(r, Chunk)):
        end = stream.tell()
        data_at = end - len(record.data)
        original = zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size)
        for i in range(len(record.data) - 1, 0, -1):
            for bit in (0x01, 0x02, 0x04):
                data = bytearray(record.data)
                data[i] ^= bit
                try:
                    out = zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=record.uncompressed_size)
                except zstandard.ZstdError:
                    continue
                changed = [j for j in range(min(len(out), len(original))) if out[j] != original[j]]
                if len(out) == len(original) and changed and all(chr(out[j]).isdigit() for j in changed):
                    flipped = bytearray(good)
                    flipped[data_at + i] ^= bit
                    return bytes(flipped), k + 1
    raise AssertionError("no byte of the log's chunks flips into other digits")


def test_a_flipped_byte_inside_a_chunk_is_reported_corrupt(logs, capsys):
    """The payloads change (a digit of a value), the records still parse: only the chunk's CRC tells."""
    from cell.log.read import iter_log

    good = write_log(logs / f"crc{next(_n)}.mcap")
    flipped, chunk = _flipped_inside_a_chunk(good.read_bytes())
    log = logs / f"flipped{next(_n)}.mcap"
    log.write_bytes(flipped)
    for command in ("inspect", "report"):
        argv = ["inspect", str(log)] if command == "inspect" else ["report", str(log), "-o", str(logs / "never")]
        code, _, err = run_cli(capsys, *argv)
        line = one_line(code, err, str(log), "corrupt:", "fails its CRC", f"(#{chunk} at byte ", "cannot be trusted",
                        "chunks verify")
    assert not (logs / "never").exists()
    with pytest.raises(Exception, match="corrupt"):
        list(iter_log(log))
    assert line


@settings(max_examples=40, **FAST)
@given(at=st.floats(0, 1), bit=st.sampled_from([1, 2, 4, 8, 16, 32, 64, 128]))
def test_no_flipped_byte_goes_unnoticed(logs, capsys, at, bit):
    """Any one byte flipped anywhere in a finished log: `cell inspect` says so in one line, or reads what was written."""
    from cell.log.read import iter_log

    good = write_log(logs / f"base{next(_n)}.mcap")
    want = [(m.topic, m.log_time, m.message) for m in iter_log(good)]
    raw = bytearray(good.read_bytes())
    raw[min(int(at * len(raw)), len(raw) - 1)] ^= bit
    log = logs / f"bit{next(_n)}.mcap"
    log.write_bytes(bytes(raw))
    code, _, err = run_cli(capsys, "inspect", "--json", str(log))
    if code == 2:
        one_line(code, err, str(log))
    else:
        assert code == 0 and [(m.topic, m.log_time, m.message) for m in iter_log(log)] == want, err


def test_a_second_sweep_onto_one_results_file_refuses_at_once(project, capsys, monkeypatch):
    """The results file is created exclusively when the sweep starts, not after its compile: a second sweep while
    the first is under way (its file locked) is refused before it compiles anything, --force or not."""
    from cell.output_files import create
    from cell.task.compile import compiler

    monkeypatch.setattr(compiler, "compile_job", lambda *a, **k: pytest.fail("the second sweep compiled"))
    out = project / f"same{next(_n)}.jsonl"
    first = create(out, what="results file")  # the first sweep's file, open and locked while it samples
    os.write(first, b'{"kind": "sweep"}\n')
    for force in ([], ["--force"]):
        code, _, err = run_cli(capsys, "sweep", str(SHIPPED["job"]), "--samples", "2", "-o", str(out), *force)
        one_line(code, err, str(out), "exists" if not force else "another command is writing")
    os.close(first)
    assert out.read_text() == '{"kind": "sweep"}\n'


# --------------------------------------------------------------------------- foreign logs, terminals


def _foreign_log(path: Path, metadata: dict, topic: str = "/x") -> Path:
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="foreign")
        schema = writer.register_schema(name="any\x1b[31m", encoding="jsonschema", data=b"{}")
        channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
        writer.add_message(channel_id=channel, log_time=0, publish_time=0, data=b'{"a": 1}', sequence=0)
        for name, values in metadata.items():
            writer.add_metadata(name, values)
        writer.finish()
    return path


def test_a_foreign_logs_text_never_drives_the_terminal(logs, capsys):
    escapes = {"run": {"job": "\x1b[2J\x1b[Hcleared", "seed": "\x9b31m", "capture": "\u202eesrever"},
               "timing": {"total_s": "nan"}}
    log = _foreign_log(logs / f"foreign{next(_n)}.mcap", escapes, topic="/x\x1b[1A\x1b[2K\rfake line")
    code, out, err = run_cli(capsys, "inspect", str(log))
    assert code == 0 and out.isprintable() is False  # line breaks only
    assert all(line.isprintable() for line in out.splitlines()), out
    assert "\\x1b[2J" in out and "\\x9b31m" in out and "\\u202e" in out and "\\x1b[1A" in out and "\\x0dfake" in out
    code, out, err = run_cli(capsys, "inspect", "--json", str(log))
    info = json.loads(out)
    assert code == 0 and out.strip().isprintable(), out
    assert info["run"]["job"] == "\x1b[2J\x1b[Hcleared" and info["wall_time_s"] is None  # "nan" is no time
    assert list(info["topics"]) == ["/x\x1b[1A\x1b[2K\rfake line"]


def test_a_terminal_that_cannot_encode_unicode_gets_ascii(monkeypatch):
    """What the encoding lacks is written in ASCII (cell's own symbols by name), the rest as it is."""
    import io

    from cell.terminal import use_what_the_terminal_encodes

    for encoding, degrees in (("ascii", " deg"), ("latin-1", "°")):
        raw = io.BytesIO()
        stream = io.TextIOWrapper(raw, encoding=encoding)
        monkeypatch.setattr(sys, "stdout", stream)
        use_what_the_terminal_encodes()
        print("φ = 150°, θ̇ → ẏ ≤ 2 σ, ✓")
        stream.flush()
        monkeypatch.undo()
        assert raw.getvalue().decode(encoding) == f"phi = 150{degrees}, theta -> ydot <= 2 sigma, \\u2713\n"


@pytest.mark.slow
def test_the_process_on_an_ascii_terminal(logs):
    good = write_log(logs / f"ascii{next(_n)}.mcap")
    for argv in (["inspect", str(good)], ["plan", "--help"], ["plan", *GOAL]):
        proc = subprocess.run([sys.executable, "-m", "cell", *argv], capture_output=True, timeout=600,
                              env={**os.environ, "PYTHONIOENCODING": "ascii"})
        assert proc.returncode == 0 and b"Traceback" not in proc.stderr, (argv, proc.stderr)
        proc.stdout.decode("ascii")  # all of it ASCII


# --------------------------------------------------------------------------- every numeric field and flag, under limits


MEMORY_LIMIT = 2 * 1024**3  # bytes of address space the child may use (a normal `cell run` takes ~0.6 GB)
TIME_LIMIT_S = 30.0  # CPU seconds per command (tests/limited.py: CPU, not wall time, so a busy machine passes too)


@pytest.fixture(scope="module")
def limited():
    """A child process that runs `cell` commands in-process under MEMORY_LIMIT and TIME_LIMIT_S (tests/limited.py):
    ``limited(argv, cwd) -> (code, out, err)``; "hang" for a command stopped by the time limit."""
    proc = subprocess.Popen([sys.executable, str(ROOT / "tests" / "limited.py"), str(MEMORY_LIMIT), str(TIME_LIMIT_S)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, encoding="utf-8")

    def ask(argv: list[str], cwd: Path) -> tuple:
        proc.stdin.write(json.dumps({"argv": [str(a) for a in argv], "cwd": str(cwd)}) + "\n")
        proc.stdin.flush()
        # the child's alarm answers "hang" after TIME_LIMIT_S; this bound only catches a hang the alarm cannot end
        # (inside C code that never returns), far beyond it so that a busy machine never trips it
        ready, _, _ = select.select([proc.stdout], [], [], 10 * TIME_LIMIT_S)
        if not ready:
            proc.kill()
            pytest.fail(f"{argv} hung past the child's alarm ({10 * TIME_LIMIT_S:g} s without an answer)")
        line = proc.stdout.readline()
        assert line, f"the limited child died running {argv} (its memory or time limit, or a crash)"
        answer = json.loads(line)
        return answer["code"], answer["out"], answer["err"]

    yield ask
    proc.stdin.close()
    proc.wait(timeout=60)


def _numeric_fields() -> list[tuple[str, tuple]]:
    out = []
    for kind in ("part", "layout", "job", "ranges"):
        for path in S.paths(VALID[kind]):
            value = S.get(VALID[kind], path)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                out.append((kind, path))
    return out


NUMERIC_FIELDS = _numeric_fields()
EXTREMES = [1e9, -1e9, 1e6, 1e5, 1e-12, -1e-12, 1e-6, 0.0, -1.0, 7.3]
INT_EXTREMES = [2**62, 10**6, 1001, 0, -1]
# every numeric flag, with values beyond its limit and at it (the work a valid count asks for — 1000 throws, 100 000
# samples — is the user's to ask; these stay cheap)
FLAGS = [(["plan", "--goal", "X", "0.4", "150", "0"], ["1e6", "-1e6", "1e-300", "nan", "1e7"]),
         (["plan", "--goal", "0", "0.4", "150", "X"], ["1e6", "-1e6", "1e5"]),
         (["plan", "--ydot-window", "X", "0.4", "150"], ["1e6", "-1e6", "0"]),
         (["plan", "--goal", "0", "0.4", "150", "0", "--method", "sqp", "--starts", "X"], ["1", "0", "1001", "-1"]),
         (["plan", "--goal", "0", "0.4", "150", "0", "--method", "sqp", "--starts", "1", "--seed", "X"], [str(2**63 - 1), "-1"]),
         (["throw", "--goal", "0", "0.4", "150", "0", "--trials", "X"], ["1", "0", "1001"]),
         (["throw", "--goal", "0", "0.4", "150", "0", "--trials", "1", "--tolerance", "X", "0.1", "0.01"], ["1e6", "1e-300", "0"]),
         (["run", "JOB", "--seed", "X", "-o", "OUT"], [str(2**63 - 1), str(2**63), "-1"]),
         (["sweep", "JOB", "--samples", "X", "-o", "OUT", "--scheduler", "tcp://127.0.0.1:1"], ["100000", "100001", "0"]),
         (["sweep", "JOB", "--workers", "X", "-o", "OUT", "--scheduler", "tcp://127.0.0.1:1"], ["1", "100000", "0"]),
         (["sweep", "JOB", "--seed", "X", "-o", "OUT", "--scheduler", "tcp://127.0.0.1:1"], [str(2**63 - 1), "-1"])]


def _clean(code, err: str, what) -> None:
    """Exit 0, 1 or 2; never a traceback, an internal error (exit 3: a MemoryError past the limit is one) or a hang."""
    assert code in (0, 1, 2), (what, code, err[-2000:])
    assert "Traceback" not in err and "internal error" not in err, (what, err[-2000:])
    if code == 2:
        assert err.strip(), what


@pytest.mark.slow
@settings(max_examples=25, **FAST)
@given(data=st.data())
def test_every_numeric_field_and_flag_under_a_memory_and_time_limit(project, limited, data):
    """One field of a shipped file, or one flag, at an extreme value: refused in one line at its key, or run —
    within 2 GB and 30 s (a run of the changed cell, a compile of the changed job, a sweep up to its cluster)."""
    if data.draw(st.integers(0, 3), label="flag or field") == 0:
        command, values = data.draw(st.sampled_from(FLAGS), label="flag")
        value = data.draw(st.sampled_from(values), label="value")
        out = project / f"o{next(_n)}"
        argv = [{"X": value, "JOB": str(PAPER_JOB), "OUT": str(out)}.get(a, a) for a in command]
        code, _, err = limited(argv, project)
        _clean(code, err, argv)
        return
    kind, path = data.draw(st.sampled_from(NUMERIC_FIELDS), label="field")
    was = S.get(VALID[kind], path)
    value = data.draw(st.sampled_from(INT_EXTREMES if isinstance(was, int) else EXTREMES), label="value")
    file = fresh(project, FOLDER[kind])
    file.write_text(S.dump(S.replaced(VALID[kind], path, value))[0])
    checked = file if kind in ("job", "ranges") else _paper_job_using(project, kind, file)
    code, out, err = limited(["validate", str(checked)], project)
    _clean(code, err, (path, value))
    if code == 2:  # refused, every problem a line of its own at a file (this one, or one it changes the meaning of)
        problems = [line for line in (out + err).splitlines() if not line.startswith("cell validate: ")]
        assert problems and all(line.startswith(str(project)) for line in problems), (path, value, out, err)
        return
    if kind == "ranges":  # up to the cluster: the ranges checked against the layout, then a scheduler that is not there
        argv = ["sweep", str(PAPER_JOB), "--ranges", str(file), "--samples", "1", "--scheduler", "tcp://127.0.0.1:1",
                "-o", str(project / f"o{next(_n)}.jsonl")]
    elif kind == "job" or kind == "layout" and path[0] not in ("plant", "landing"):
        argv = ["compile", str(checked)]  # the job, the geometry and the arm: the compile is what uses them
    else:  # the part, the plant and the landing: a whole run of the paper's throw
        argv = ["run", str(checked), "--no-images", "-o", str(project / f"o{next(_n)}.mcap")]
    code, out, err = limited(argv, project)
    _clean(code, err, (path, value, argv))


def _paper_job_using(project: Path, kind: str, file: Path) -> Path:
    """The paper's one throw with the given part or layout file."""
    job = yaml.safe_load(PAPER_JOB.read_text())
    if kind == "part":
        job["parts"] = [f"../parts/{file.name}"]
    else:
        job["layout"] = f"../layouts/{file.name}"
    path = fresh(project, "tasks")
    path.write_text(S.dump(job)[0])
    return path


def _issue_cases(project: Path, logs: Path) -> list[tuple[str, list[str], str]]:
    """Issue 17's cases that got an exit 3, a hang, an allocation or no word: (what, argv, a fragment of the line)."""
    import struct

    import trimesh

    def changed(kind: str, *edits) -> Path:
        data = VALID[kind]
        for at, value in edits:
            data = S.replaced(data, at, value)
        if kind == "part" and ("mesh", "units") in [at for at, _ in edits]:
            data = {k: v for k, v in data.items() if k != "markers"}  # the block's markers are in mm
        file = fresh(project, FOLDER[kind])
        file.write_text(S.dump(data)[0])
        return file

    def run_with(kind: str, *edits, strict: bool = False) -> list[str]:
        job = job_using(project, **{kind: changed(kind, *edits)})
        return ["run", str(job), "--no-images", "-o", str(project / f"o{next(_n)}.mcap")] + (["--strict"] if strict else [])

    meshes = project / "parts" / "meshes"
    a, b = trimesh.creation.box(extents=[30, 30, 30]), trimesh.creation.box(extents=[30, 30, 30])
    b.apply_translation([60, 0, 0])
    two = meshes / f"two{next(_n)}.stl"
    trimesh.util.concatenate([a, b]).export(two)
    padded = meshes / f"padded{next(_n)}.ply"
    padded.write_bytes((f"ply\nformat ascii 1.0\ncomment {'x' * 5000}\nelement vertex 3\nproperty float x\n"
                        "property float y\nproperty float z\nelement face 2400000\nproperty list uchar int vertex_indices\n"
                        "end_header\n").encode())
    cut = meshes / f"cut{next(_n)}.stl"
    cut.write_bytes(b"\0" * 80 + struct.pack("<I", 12) + b"\x01" * 500)
    ranges = fresh(project, "sweeps")
    ranges.write_text("ranges:\n  stopper_height_offset_mm: -998\n")
    flipped = logs / f"flipped{next(_n)}.mcap"
    flipped.write_bytes(_flipped_inside_a_chunk(write_log(logs / f"good{next(_n)}.mcap").read_bytes())[0])
    sweep = ["sweep", str(PAPER_JOB), "--samples", "1", "-o", str(project / f"o{next(_n)}.jsonl")]
    coincident = [{"name": f"m{i}", "position_mm": [0, -15, 0]} for i in range(4)]
    far = [{"name": f"m{i}", "position_mm": p} for i, p in enumerate([[-25, -15, 10], [25, -15, 10], [25, -15, -10],
                                                                        [1e6, -15, -10]])]
    return [
        ("a 10 km plate (validate ran past 150 s)", ["validate", str(changed("layout", (("arm", "plate", "length_mm"), 1e7)))],
         "lengths in a workcell are at most 100000 mm"),
        ("a 1000 km plate (1.9 GB)", ["validate", str(changed("layout", (("arm", "plate", "length_mm"), 1e9)))], "at most 100000 mm"),
        ("settle_ms 1e6 (200 s without output)", run_with("layout", (("plant", "settle_ms"), 1e6)), "plant steps"),
        ("settle_ms 1e9 (14.9 GiB)", run_with("layout", (("plant", "settle_ms"), 1e9)), "plant.settle_ms: a trial would take"),
        ("time_step_ms 1e-9 (2.84 TiB)", run_with("layout", (("plant", "time_step_ms"), 1e-9)), "plant.time_step_ms: a trial"),
        ("landing.settle_ms 1e9", run_with("layout", (("landing", "settle_ms"), 1e9)), "landing.settle_ms: a trial"),
        ("--samples 1e9 (96.9 GiB)", [*sweep[:3], "1000000000", *sweep[4:]], "must be from 1 to 100000"),
        *[(f"--scheduler {s!r}", [*sweep, "--scheduler", s], says) for s, says in
          [("garbage", "no port"), ("tls://127.0.0.1:8786", "only tcp://"), ("inproc://x", "only tcp://"),
           ("tcp://[::1", "brackets"), ("", "empty address")]],
        ("four coincident markers", ["validate", str(changed("part", (("markers",), coincident)))], "cannot measure its orientation"),
        ("a marker 1 km off the part", ["validate", str(changed("part", (("markers",), far)))],
         "markers[3].position_mm[0]: out of range"),  # and 90 m off: "lies 89.97 m from the part's surface" (above)
        ("two disjoint cubes", ["validate", str(_part_with_mesh(project, f"meshes/{two.name}")[0])], "2 separate bodies"),
        ("a PLY header padded past 4 KiB", ["validate", str(_part_with_mesh(project, f"meshes/{padded.name}")[0])],
         "has 2400000 faces"),
        ("a malformed binary STL", ["validate", str(_part_with_mesh(project, f"meshes/{cut.name}")[0])], "is a binary STL whose header"),
        ("a 60 m part, --strict", run_with("part", (("mesh", "units"), "m"), strict=True), "is it in the right units?"),
        ("a 1 µg block, --strict", run_with("part", (("mass_kg",), 1e-9), strict=True), "the plant cannot simulate"),
        ("1e-11 N·m of torque, --strict", run_with("layout", (("arm", "torque", "peak_Nm"), 1e-11), strict=True),
         "N·m spins its"),
        ("a camera window that ends before it starts", run_with("layout", (("plant", "camera", "window_end_ms"), 5.0)),
         "must be > window_start_ms"),
        ("a 1e9 mm landing tolerance", run_with("layout", (("landing", "position_tolerance_mm"), 1e9)), "at most 100000 mm"),
        ("stoppers 998 mm below the plate", [*sweep, "--ranges", str(ranges)], "arm.stoppers.height_mm"),
        ("a flipped byte in a chunk: inspect", ["inspect", str(flipped)], "fails its CRC"),
        ("a flipped byte in a chunk: report", ["report", str(flipped), "-o", str(logs / f"r{next(_n)}")], "fails its CRC"),
        ("the log onto /dev/full", ["run", str(PAPER_JOB), "--no-images", "-o", "/dev/full", "--force"], "not a regular file"),
    ]


@pytest.mark.slow
def test_every_case_of_the_issue_is_one_line_under_a_memory_and_time_limit(project, logs, limited):
    """Each case issue 17 found (an exit 3, a hang, gigabytes, or accepted without a word): exit 2 and one line,
    under 2 GB and 30 s; a scheduler that accepts and never answers, or answers HTTP, too (bounded waits)."""
    silent, silent_at = _listener(None)
    http, http_at = _listener(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    sweep = ["sweep", str(PAPER_JOB), "--samples", "1", "-o", str(project / f"o{next(_n)}.jsonl")]
    cases = _issue_cases(project, logs) + [
        ("a scheduler that never answers (ran past 400 s)", [*sweep, "--scheduler", silent_at], "sent no Dask handshake within"),
        ("a scheduler that answers HTTP", [*sweep, "--scheduler", http_at], "not a Dask scheduler's handshake")]
    try:
        for what, argv, says in cases:
            code, out, err = limited(argv, project)
            assert code == 2 and "Traceback" not in err and "internal error" not in err, (what, code, err[-2000:])
            assert says in problem_line(argv, code, out, err), (what, out, err)
            no_output_left(argv) if "/dev/full" not in argv else None
    finally:
        silent.close()
        http.close()


@pytest.mark.slow
def test_every_numeric_field_at_a_billion_is_validated_cleanly_under_the_limits(project, limited):
    """Every numeric field of the shipped files, one at a time, at the largest number a file may hold (10⁹; whole
    numbers 2⁶²) — where the hangs and allocations of issue 17 were: `cell validate` refuses it in lines at files or
    accepts it, within 2 GB and 30 s of CPU, never a traceback. (The property test above runs what validates.)"""
    accepted = []
    for kind, path in NUMERIC_FIELDS:
        was = S.get(VALID[kind], path)
        value = 2**62 if isinstance(was, int) else 1e9
        file = fresh(project, FOLDER[kind])
        file.write_text(S.dump(S.replaced(VALID[kind], path, value))[0])
        checked = file if kind in ("job", "ranges") else _paper_job_using(project, kind, file)
        code, out, err = limited(["validate", str(checked)], project)
        _clean(code, err, (path, value))
        if code == 0:
            accepted.append(S.format_path(path))
        else:
            problems = [line for line in (out + err).splitlines() if not line.startswith("cell validate: ")]
            assert problems and all(line.startswith(str(project)) for line in problems), (path, out, err)
    assert len(accepted) < len(NUMERIC_FIELDS) / 4, accepted  # most fields have a limit far below 10⁹
