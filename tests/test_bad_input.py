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
import itertools
import json
import math
import os
import shutil
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cell.limits import MAX_ERRORS, MAX_LOG_CHUNK_BYTES, MAX_MESH_BYTES, MAX_TEXT_CHARS
from tests import strategies as S
from conftest import ROOT, cell_process, run_cli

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
