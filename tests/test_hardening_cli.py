"""Issue 13, CLI outputs: every bad output path is refused in one line, exit 2, before any work,
with nothing written; Ctrl-C prints one line and exits 130, leaving no file behind."""

import errno
import fcntl
import json
import os
import pty
import re
import select
import signal
import struct
import subprocess
import termios
import time
import tomllib
from pathlib import Path

import pytest

import planner.cli.files as cli_files
import stability
from conftest import ROOT
from planner.cli import main
from stability import GrasplessError

SCENARIOS = ROOT / "examples" / "scenarios"
PAPER_PUSH = SCENARIOS / "paper_push.toml"
SWEEP = ROOT / "examples" / "sweeps" / "friction.toml"
SCRIPT = ROOT / ".venv" / "bin" / "graspless"
LONG = "a" * 300  # bytes of one name: more than any Linux filesystem takes (255)


@pytest.fixture
def no_work(monkeypatch):
    """Planning, sweeping and benchmarking fail the test if they start: checks come first."""
    import planner.models.build
    import planner.plans.plan
    import robots.sweep
    import stability.batch

    def started(*args, **kwargs):
        raise AssertionError("the work started before the outputs were checked")

    for module, name in [(planner.models.build, "PushModel"), (planner.models.build, "LiveStabilityModel"),
                         (planner.models.build, "ModeModel"), (planner.plans.plan, "plan"),
                         (robots.sweep, "run_sweep"), (stability.batch, "run_tasks")]:
        monkeypatch.setattr(module, name, started)


def refused(capsys, argv, *words, folder=None):
    """``main(argv)`` exits 2 with exactly one line naming ``words``, no traceback, nothing on
    stdout and nothing new in ``folder``; returns the line."""
    before = sorted(os.listdir(folder)) if folder is not None else None
    assert main([str(a) for a in argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("graspless: error: "), err
    for word in words:
        assert str(word) in err, (word, err)
    assert ".tmp" not in err and ".staging" not in err  # the user's names, never the temporaries
    if folder is not None:
        assert sorted(os.listdir(folder)) == before
    return err.strip()


# 4. names too long -------------------------------------------------------------------------------

@pytest.mark.parametrize("command, option, name", [
    ("plan", "--output", f"{LONG}.json"),
    ("plan", "--plot", f"{LONG}.png"),
    ("sweep", "--output", f"{LONG}.csv"),
    ("sweep", "--plot", f"{LONG}.png"),
    ("bench", "--out", LONG),
    ("plan", "--output", f"{LONG}/plan.json"),  # a folder's name
])
def test_a_name_too_long_is_refused_before_any_work(tmp_path, capsys, no_work, command, option, name):
    path = tmp_path / name
    argv = {"plan": ["plan", PAPER_PUSH, "--time", "0.5"], "sweep": ["sweep", SWEEP],
            "bench": ["bench", PAPER_PUSH, "--planners", "RRTConnect", "--runs", "1"]}[command]
    line = refused(capsys, [*argv, option, path], f"{path}: {option}: ",
                   "Expected file and folder names of at most 255 bytes, got 30", folder=tmp_path)
    assert "File name too long" not in line


def test_bench_result_names_too_long_for_the_folder(tmp_path, capsys, no_work):
    """A 250-byte scenario name fits, but its '<name>_min_z.png' (260 bytes) does not."""
    scenario = tmp_path / f"{'s' * 250}.toml"
    scenario.write_text(PAPER_PUSH.read_text())
    out = tmp_path / "out"
    refused(capsys, ["bench", scenario, "--planners", "RRTConnect", "--runs", "1", "--out", out],
            f"{out / ('s' * 250)}_min_z.png: --out: Expected file and folder names of at most 255 bytes, got 260",
            folder=tmp_path)


# 5. bench --out folders that cannot be made -------------------------------------------------------

def test_bench_out_a_dangling_symlink(tmp_path, capsys, no_work):
    link = tmp_path / "results"
    link.symlink_to(tmp_path / "gone")
    refused(capsys, ["bench", PAPER_PUSH, "--planners", "RRTConnect", "--runs", "1", "--out", link],
            f"{link}: --out: cannot write there: it is a link to '{tmp_path / 'gone'}', which does not exist",
            folder=tmp_path)
    assert not (tmp_path / "gone").exists()


@pytest.mark.parametrize("out, words", [
    ("/proc/graspless-bench", "cannot create the folder: No such file or directory"),
    ("/sys/graspless-bench", "cannot create the folder: "),
    ("/proc", "cannot create a file in '/proc'"),  # an existing folder that takes no files
    ("{tmp}/file/out", "cannot write there: '{tmp}/file' is not a folder"),
])
def test_bench_out_unwritable_is_refused_before_any_work(tmp_path, capsys, no_work, out, words):
    (tmp_path / "file").write_text("")
    out, words = (s.replace("{tmp}", str(tmp_path)) for s in (out, words))
    refused(capsys, ["bench", PAPER_PUSH, "--planners", "RRTConnect", "--runs", "1", "--out", out],
            f"{out}: --out: {words}", folder=tmp_path)


def test_staging_cleans_up_when_the_folder_cannot_be_made(tmp_path):
    """The clean-up used to list the folder it could not make (a traceback after the error)."""
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "out"
    with pytest.raises(GrasplessError) as caught:
        with cli_files.staging(out, ["benchmark.db"]):
            pass
    assert caught.value.field == "--out" and caught.value.source == str(out)
    assert os.listdir(tmp_path) == ["file"]


def test_staging_errors_name_the_results_not_the_staging_folder(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(GrasplessError) as caught:
        with cli_files.staging(out, ["benchmark.db"]) as stage:
            raise OSError(errno.ENOSPC, "No space left on device", str(stage / "benchmark.db"))
    assert str(caught.value) == f"{out / 'benchmark.db'}: --out: cannot write the results: No space left on device"
    with pytest.raises(GrasplessError) as caught:
        with cli_files.staging(out, ["benchmark.db"]) as stage:
            raise GrasplessError("ompl_benchmark_statistics failed: x", source=str(stage / "benchmark.db"))
    assert str(caught.value) == f"{out / 'benchmark.db'}: --out: ompl_benchmark_statistics failed: x"
    assert os.listdir(tmp_path) == []  # the folder made for the run is removed again


# 6. two outputs of one name -------------------------------------------------------------------------

def test_plan_output_and_plot_of_one_name(tmp_path, capsys, no_work, monkeypatch):
    same = tmp_path / "same.png"
    refused(capsys, ["plan", PAPER_PUSH, "-o", same, "--plot", same],
            f"{same}: --plot: cannot write there: --output names the same file ({same})", folder=tmp_path)
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)  # relative and absolute
    refused(capsys, ["plan", PAPER_PUSH, "-o", "x.png", "--plot", tmp_path / "sub" / ".." / "x.png"],
            "--plot: cannot write there: --output names the same file (x.png)", folder=tmp_path)
    (tmp_path / "link.png").symlink_to(tmp_path / "sub" / "plan.json")  # a link to a file not yet there
    refused(capsys, ["plan", PAPER_PUSH, "-o", "sub/plan.json", "--plot", "link.png"],
            "link.png: --plot: cannot write there: --output names the same file (sub/plan.json)", folder=tmp_path)


def test_sweep_table_and_plot_of_one_file(tmp_path, capsys, no_work):
    table = tmp_path / "t.csv"
    table.write_text("kept\n")
    (tmp_path / "t.png").symlink_to(table)
    refused(capsys, ["sweep", SWEEP, "-o", table, "--plot", tmp_path / "t.png"],
            f"{tmp_path / 't.png'}: --plot: cannot write there: --output names the same file ({table})",
            folder=tmp_path)
    assert table.read_text() == "kept\n"


# 7. an output that is an input ------------------------------------------------------------------------

@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "pp.toml"
    path.write_text(PAPER_PUSH.read_text())
    return path


@pytest.mark.parametrize("option, how", [("-o", "same path"), ("-o", "relative"), ("-o", "symlink"),
                                         ("-o", "hard link"), ("--plot", "symlink"), ("--plot", "hard link")])
def test_plan_output_that_is_the_scenario(tmp_path, capsys, no_work, monkeypatch, scenario, option, how):
    """(--plot takes .png, .pdf and .svg only: it names a scenario through links alone.)"""
    text = scenario.read_text()
    suffix = ".png" if option == "--plot" else ".json"
    if how == "same path":
        out = scenario
    elif how == "relative":
        (tmp_path / "sub").mkdir()
        monkeypatch.chdir(tmp_path)
        out = Path("sub/../pp.toml")
    elif how == "symlink":
        out = tmp_path / f"link{suffix}"
        out.symlink_to(scenario)
    else:
        out = tmp_path / f"hard{suffix}"
        os.link(scenario, out)
    name = "--output" if option == "-o" else "--plot"
    refused(capsys, ["plan", scenario, option, out],
            f"{out}: {name}: cannot write there: it is an input, the scenario file {scenario}", folder=tmp_path)
    assert scenario.read_text() == text


def test_sweep_output_that_is_the_sweep_or_its_scene(tmp_path, capsys, no_work):
    sweep = tmp_path / "s.toml"
    scene = tmp_path / "scene.toml"
    scene.write_text((ROOT / "examples" / "scenes" / "paper_two_point_push.toml").read_text())
    sweep.write_text(SWEEP.read_text().replace('scene = "../scenes/paper_two_point_push.toml"',
                                               'scene = "scene.toml"'))
    texts = sweep.read_text(), scene.read_text()
    (tmp_path / "t.csv").symlink_to(sweep)
    refused(capsys, ["sweep", sweep, "-o", tmp_path / "t.csv"],
            f"{tmp_path / 't.csv'}: --output: cannot write there: it is an input, the sweep file {sweep}",
            folder=tmp_path)
    os.link(scene, tmp_path / "h.png")
    refused(capsys, ["sweep", sweep, "--plot", tmp_path / "h.png"],
            f"{tmp_path / 'h.png'}: --plot: cannot write there: it is an input, the scene file {scene}",
            folder=tmp_path)
    assert (sweep.read_text(), scene.read_text()) == texts


def test_bench_results_that_are_a_scenario(tmp_path, capsys, no_work):
    """A JSON scenario inside --out whose name is that of its own log (any suffix but .toml is JSON)."""
    out = tmp_path / "out"
    out.mkdir()
    scenario = out / "pp.log"
    scenario.write_text(json.dumps(tomllib.loads(PAPER_PUSH.read_text())))
    text = scenario.read_text()
    refused(capsys, ["bench", scenario, "--planners", "RRTConnect", "--runs", "1", "--out", out],
            f"{scenario}: --out: cannot write there: it is an input, the scenario file {scenario}", folder=out)
    assert scenario.read_text() == text


# 8. folders that cannot be written to, found before the work -------------------------------------------

@pytest.mark.parametrize("argv, path, option, words", [
    (["plan", PAPER_PUSH, "--time", "0.5", "-o"], "/proc/plan.json", "--output",
     "cannot create a file in '/proc': No such file or directory"),
    (["plan", PAPER_PUSH, "--time", "0.5", "--plot"], "/proc/plan.png", "--plot", "cannot create a file in '/proc'"),
    (["plan", PAPER_PUSH, "--time", "0.5", "-o"], "/sys/plan.json", "--output", "cannot create a file in '/sys'"),
    (["sweep", SWEEP, "-o"], "/proc/t.csv", "--output", "cannot create a file in '/proc'"),
    (["sweep", SWEEP, "--plot"], "/proc/t.png", "--plot", "cannot create a file in '/proc'"),
    (["plan", PAPER_PUSH, "-o"], "{tmp}/file/x.json", "--output", "cannot write there: '{tmp}/file' is not a folder"),
])
def test_unwritable_folders_are_refused_before_any_work(tmp_path, capsys, no_work, argv, path, option, words):
    (tmp_path / "file").write_text("")
    path, words = (s.replace("{tmp}", str(tmp_path)) for s in (path, words))
    start = time.perf_counter()
    refused(capsys, [*argv, path], f"graspless: error: {path}: {option}: {words}", folder=tmp_path)
    assert time.perf_counter() - start < 5.0  # nothing was planned or swept


def test_a_later_write_error_names_the_users_path(tmp_path):
    """After the checks (a full disk, say), the error names the user's file, not its temporary."""
    good, bad = cli_files.Output(tmp_path / "plan.json", "--output"), cli_files.Output(tmp_path / "plan.png", "--plot")

    def full(tmp):
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp))

    with pytest.raises(GrasplessError) as caught:
        cli_files.write_files([(good, lambda tmp: tmp.write_text("{}")), (bad, full)])
    assert str(caught.value) == f"{tmp_path / 'plan.png'}: --plot: cannot write the file: No space left on device"
    assert os.listdir(tmp_path) == []  # neither file, no temporary


def test_long_names_get_short_distinct_temporaries(tmp_path):
    """A 250-byte name is valid, and its temporary must be too (it used to be 'name' + 14 bytes)."""
    outputs = [cli_files.Output(tmp_path / f"{'p' * 245}{k}.json", "--output") for k in range(2)]
    temporaries = {o.temporary for o in outputs}
    assert len(temporaries) == 2 and all(len(t.name) <= 255 and t.parent == tmp_path for t in temporaries)
    cli_files.write_files([(o, lambda tmp: tmp.write_text("{}")) for o in outputs])
    assert sorted(os.listdir(tmp_path)) == sorted(o.path.name for o in outputs)


# 10. empty paths ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["plan", PAPER_PUSH, "-o", ""], "graspless: error: --output: Expected a file path, got an empty one"),
    (["plan", PAPER_PUSH, "--plot", ""], "graspless: error: --plot: Expected a file path, got an empty one"),
    (["sweep", SWEEP, "-o", ""], "graspless: error: --output: Expected a file path, got an empty one"),
    (["sweep", SWEEP, "--plot", ""], "graspless: error: --plot: Expected a file path, got an empty one"),
    (["bench", PAPER_PUSH, "--planners", "RRTConnect", "--out", ""],
     "graspless: error: --out: Expected a folder path, got an empty one"),
])
def test_empty_output_paths_name_the_option(tmp_path, capsys, no_work, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert refused(capsys, argv, folder=tmp_path) == message


# 9. Ctrl-C ------------------------------------------------------------------------------------------------

def test_interrupt_in_any_command_is_one_line_and_130(tmp_path, capsys, monkeypatch):
    """KeyboardInterrupt anywhere in a command: one line, exit 130, no output file, no temporary."""
    import robots.sweep

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    def status(argv):
        try:
            return main(argv)
        except KeyboardInterrupt:  # not raised into pytest, which would end the session
            pytest.fail("KeyboardInterrupt came out of main()")

    monkeypatch.setattr(robots.sweep, "run_sweep", interrupted)
    assert status(["sweep", str(SWEEP), "-o", str(tmp_path / "t.csv"), "--plot", str(tmp_path / "t.png")]) == 130
    assert capsys.readouterr() == ("", "graspless: interrupted\n")
    monkeypatch.setattr(stability, "evaluate", interrupted)
    assert status(["z", str(ROOT / "examples" / "paper" / "stationary.json")]) == 130
    assert capsys.readouterr() == ("", "graspless: interrupted\n")
    assert os.listdir(tmp_path) == []


def test_interrupt_while_writing_leaves_no_temporary(tmp_path):
    """Ctrl-C after the plan's temporary is written, while the picture is drawn: neither file."""
    def drawing(tmp):
        tmp.write_text("half a picture")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cli_files.write_files([(cli_files.Output(tmp_path / "plan.json", "--output"), lambda tmp: tmp.write_text("{}")),
                          (cli_files.Output(tmp_path / "plan.png", "--plot"), drawing)])
    assert os.listdir(tmp_path) == []


def _interrupt_when(argv: list, cwd: Path, ready: str, group: bool = False) -> tuple[int, str, float]:
    """Run ``argv`` with stderr on a terminal (so that the progress bars show), send SIGINT once
    ``ready`` has appeared on it (to the process group, as a terminal's Ctrl-C does, when
    ``group``); returns (status, what stderr showed, seconds from the signal to the exit)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 160, 0, 0))  # tqdm draws nothing in 0 columns
    process = subprocess.Popen([str(a) for a in argv], cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=slave, start_new_session=True)
    os.close(slave)
    shown = b""

    def read(until: float, stop=lambda: False) -> None:
        nonlocal shown
        while time.monotonic() < until and not stop():
            if select.select([master], [], [], 0.05)[0]:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the other end is closed: the process has ended
                    return
                if not chunk:
                    return
                shown += chunk
            elif process.poll() is not None:
                return

    try:
        read(time.monotonic() + 120, lambda: ready.encode() in shown)
        assert ready.encode() in shown, f"never saw {ready!r}: {shown.decode(errors='replace')[-2000:]}"
        sent = time.monotonic()
        if group:
            os.killpg(process.pid, signal.SIGINT)
        else:
            process.send_signal(signal.SIGINT)
        read(sent + 20)
        status = process.wait(timeout=20)
        return status, shown.decode(errors="replace"), time.monotonic() - sent
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        process.stdout.close()
        os.close(master)


def _lines(terminal: str) -> list[str]:
    """The lines a terminal keeps: progress bars (redrawn after carriage returns) dropped."""
    text = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", terminal).replace("\r\n", "\n")  # a terminal's line ends
    return [part.strip() for line in text.split("\n") for part in line.split("\r")[-1:] if part.strip()]


@pytest.mark.skipif(not SCRIPT.exists(), reason="needs the installed console script (make .venv/.installed)")
def test_ctrl_c_during_planning(tmp_path):
    """SIGINT while OMPL plans (its progress bar is up) stops it within a second: one line,
    status 130, no plan file and no temporary. The run asks for 30 s of planning."""
    status, shown, seconds = _interrupt_when(
        [SCRIPT, "plan", PAPER_PUSH, "--time", "30", "-o", "out.json", "--plot", "out.png"], tmp_path, "plan RRTstar")
    assert status == 130, shown
    assert "Traceback" not in shown and "KeyboardInterrupt" not in shown
    assert [line for line in _lines(shown) if not line.startswith("building the z table")] == \
        ["graspless: interrupted"], shown
    assert seconds < 5.0
    assert os.listdir(tmp_path) == []


@pytest.mark.skipif(not SCRIPT.exists(), reason="needs the installed console script (make .venv/.installed)")
def test_ctrl_c_during_a_benchmark(tmp_path):
    """Ctrl-C reaches the benchmark's child process too: only the parent speaks, one line, 130,
    no --out folder left."""
    status, shown, seconds = _interrupt_when(
        [SCRIPT, "bench", PAPER_PUSH, "--planners", "RRTstar", "--runs", "3", "--time", "10", "--out", "res"],
        tmp_path, "bench paper_push", group=True)
    assert status == 130, shown
    assert "Traceback" not in shown and "KeyboardInterrupt" not in shown
    assert _lines(shown) == ["graspless: interrupted"], shown
    assert seconds < 5.0
    assert os.listdir(tmp_path) == []
