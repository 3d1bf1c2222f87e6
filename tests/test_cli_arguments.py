"""Issue 16: every bad input the README promises about exits 2 with one line naming it, nothing of the user's touched.

Most cases call :func:`naoslam.cli.main` in-process (the checks run before any
work starts, so they are fast); a few need a process of their own (Ctrl-C, the
working directory's ``worlds/``, a live emulator's link).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from naoslam import arguments
from naoslam.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]

BOX = """
[[objects]]
name = "{name}"
shape = "box"
size = [0.1, 0.1, 0.9]
position = [{x}, {y}]
color = [0.1, 0.65, 0.15]
landmark = true
"""


def world_text(name="w", objects=((1.0, 0.0),), walls=()):
    text = f'name = "{name}"\n[robot]\nstart = [0.0, 0.0, 0.0]\n[mission]\nkind = "approach"\n'
    for i, (x, y) in enumerate(objects):
        text += BOX.format(name=f"o{i}", x=x, y=y)
    for i, (a, b) in enumerate(walls):
        text += f'[[walls]]\nname = "wall{i}"\nstart = {list(a)}\nend = {list(b)}\nheight = 1.0\nthickness = 0.05\n'
    return text


def usage(capsys, *argv):
    """main(argv) -> exit code 2 and one stderr line; returns that line."""
    try:
        rc = main(list(argv))
    except SystemExit as e:  # argparse's own errors
        rc = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


# -- the checking layer ------------------------------------------------------------
def test_real_and_integer_types_name_the_range():
    t = arguments.Real(0.0, 0.05)
    assert t("0.01") == 0.01
    for bad in ("nan", "inf", "-inf", "-1", "0.06", "x", ""):
        with pytest.raises(argparse.ArgumentTypeError, match=r"\[0, 0.05\]"):
            t(bad)
    n = arguments.Integer(1, 10)
    assert n("3") == 3
    for bad in ("0", "11", "2.5", "1e3", "three"):
        with pytest.raises(argparse.ArgumentTypeError, match="1..10"):
            n(bad)


def test_safe_name_never_leaves_results():
    for name in ("w/../x", "..", "../../etc", "/abs", "a\\b", ".hidden", "", "名前"):
        out = arguments.default_out(name)
        assert out.parent == Path("results") and len(out.parts) == 2, (name, out)
        assert out.name not in ("", ".", "..") and not out.name.startswith(".")
    assert arguments.safe_name("名前") == "名前"


# -- numeric options ------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["run", "--seed", "-1"], ["run", "--veer", "nan"], ["run", "--veer", "inf"],
                                  ["run", "--veer", "-1"], ["sweep", "--runs", "2", "--veer", "nan"],
                                  ["sweep", "--runs", "2", "--first-seed", "-3"]])
def test_bad_numbers_exit_2_before_anything(capsys, tmp_path, argv):
    out = tmp_path / "out"
    line = usage(capsys, *argv, "--out", str(out))
    assert argv[-2] in line and argv[-1] in line
    assert not out.exists()  # nothing started: a sweep rejects them before its first run


def _numeric_options():
    """(subcommand, option, type) of every option whose type is a checked number, and the raw ones."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    checked, raw = [], []
    for name, p in sub.choices.items():
        for a in p._actions:
            if not a.option_strings:
                continue
            if isinstance(a.type, arguments.Real):
                checked.append((name, a.option_strings[-1], a.type))
            elif a.type in (int, float):
                raw.append((name, a.option_strings[-1]))
    return checked, raw


NUMERIC, RAW = _numeric_options()
#: What each subcommand needs besides the option under test, to reach the option's check.
REQUIRED = {"recognize": ["x.png"], "learn-landmark": ["x.png", "--out", "p.toml"], "sweep": ["--runs", "1"],
            "calibrate-gait": ["run", "--out", "g.toml"], "replay": ["run"], "evaluate-recognition": ["images", "--labels", "l.json"]}


def test_every_numeric_option_is_checked():
    assert not RAW, f"numeric options with a bare int/float type (use naoslam.arguments.Real/Integer): {RAW}"
    assert len(NUMERIC) >= 10 and {n for n, _, _ in NUMERIC} >= {"run", "sweep", "analyze", "emulate"}


def _bad_values(t: arguments.Real):
    junk = st.sampled_from(["nan", "inf", "-inf", "NaN", "", "x", "1,5", "0x10", " "])
    out = [junk]
    if isinstance(t, arguments.Integer):
        if t.lo is not None:
            out.append(st.integers(max_value=t.lo - 1).map(str))
        if t.hi is not None:
            out.append(st.integers(min_value=t.hi + 1).map(str))
        out.append(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False).filter(
            lambda v: v != int(v)).map(repr))
        return st.one_of(out)
    if t.lo is not None:
        below = st.floats(max_value=float(t.lo), allow_nan=False, allow_infinity=False)
        out.append(below.filter(lambda v: not t.contains(v)).map(repr))
    if t.hi is not None:
        above = st.floats(min_value=float(t.hi), allow_nan=False, allow_infinity=False)
        out.append(above.filter(lambda v: not t.contains(v)).map(repr))
    return st.one_of(out)


#: learn-landmark --roi x,y,w,h (pixels): four integers, x, y >= 0 and w, h > 0.
_BAD_ROI = st.one_of(
    st.tuples(st.integers(-50, -1), st.integers(0, 50), st.integers(1, 50), st.integers(1, 50)),
    st.tuples(st.integers(0, 50), st.integers(0, 50), st.integers(-50, 0), st.integers(1, 50)),
    st.tuples(st.integers(0, 50), st.integers(0, 50), st.integers(1, 50), st.integers(-50, 0)),
).map(lambda t: ",".join(map(str, t))) | st.sampled_from(["1,2,3", "1,2,3,4,5", "a,b,c,d", "1.5,2,3,4", ""])


@st.composite
def bad_option(draw):
    if draw(st.integers(0, len(NUMERIC))) == len(NUMERIC):
        return "learn-landmark", "--roi", draw(_BAD_ROI)
    name, option, t = draw(st.sampled_from(NUMERIC))
    return name, option, draw(_bad_values(t))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=bad_option())
def test_property_every_numeric_option_rejects_bad_values(capsys, case):
    name, option, value = case
    line = usage(capsys, name, *REQUIRED.get(name, []), f"{option}={value}")
    assert option in line, line


# -- paths -------------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["run"], ["sweep", "--runs", "1"], ["analyze"], ["recognize", "x.png"],
                                  ["evaluate-recognition", "images", "--labels", "l.json"]])
def test_out_naming_a_file_is_refused_and_left_alone(capsys, tmp_path, argv):
    f = tmp_path / "mine.txt"
    f.write_text("precious")
    opt = "--debug-dir" if argv[0] == "recognize" else "--out"
    line = usage(capsys, *argv, opt, str(f))
    assert str(f) in line and opt in line
    assert f.read_text() == "precious"


@pytest.mark.parametrize("argv", [["run"], ["sweep", "--runs", "1"], ["analyze"], ["recognize", "x.png"],
                                  ["learn-landmark", "x.png"]])
@pytest.mark.parametrize("where", ["/proc/naoslam-test/out", "/proc/naoslam-test", "FILE/sub"])
def test_out_that_cannot_be_written(capsys, tmp_path, argv, where):
    f = tmp_path / "file"
    f.write_text("x")
    path = where.replace("FILE", str(f))
    if argv[0] == "learn-landmark":
        path += ".toml"
    opt = "--debug-dir" if argv[0] == "recognize" else "--out"
    line = usage(capsys, *argv, opt, path)
    assert path in line
    assert f.read_text() == "x"


def test_learn_landmark_out_missing_parent(capsys, tmp_path):
    line = usage(capsys, "learn-landmark", "x.png", "--out", str(tmp_path / "no" / "p.toml"))
    assert "does not exist" in line


def test_run_failure_message_is_true(tmp_path):
    """A run that fails after its folder was chosen says what it wrote, nothing else (here: a fault)."""
    from naoslam import cli

    assert cli._written(tmp_path, time.time()) == f"nothing written in {tmp_path}"


# -- worlds ---------------------------------------------------------------------------------
def test_world_is_a_folder_or_not_utf8(capsys, tmp_path):
    line = usage(capsys, "run", "--world", str(tmp_path), "--out", str(tmp_path / "o"))
    assert str(tmp_path) in line and "folder" in line
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "\xff\xfe"\n')
    line = usage(capsys, "run", "--world", str(bad), "--out", str(tmp_path / "o"))
    assert str(bad) in line and "UTF-8" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("objects,walls,named", [
    (((0.12, 0.0),), (), "o0"),             # a box over the toes
    (((1.0, 0.0), (-0.08, 0.05)), (), "o1"),  # one behind the heels
    ((), (((-1.0, 0.1), (1.0, 0.1)),), "wall0"),  # a wall across the feet
])
def test_world_touching_the_start_is_a_bad_world(capsys, tmp_path, objects, walls, named):
    w = tmp_path / "touch.toml"
    w.write_text(world_text(objects=objects, walls=walls))
    line = usage(capsys, "run", "--world", str(w), "--out", str(tmp_path / "o"))
    assert str(w) in line and repr(named) in line
    assert not (tmp_path / "o").exists()


def test_emulator_names_what_touches_the_body_beyond_the_feet(tmp_path):
    """A box beside the arm (clear of the feet): the emulator's own contact check, the same typed error."""
    from emulator import EmulatedRobot
    from naoslam.errors import FormatError
    from naoslam.world import load_world

    w = tmp_path / "arm.toml"
    w.write_text(world_text(objects=((0.0, 0.17),)))
    world = load_world(w)  # the feet are clear
    with pytest.raises(FormatError, match=r"arm.toml: robot.start .*touches 'o0'"):
        EmulatedRobot(world, seed=0)


def test_world_name_with_dotdot_writes_inside_results(tmp_path):
    w = tmp_path / "w.toml"
    w.write_text(world_text(name="w/../../x"))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["run", "--world", str(w), "--quiet"]) in (0, 3)
    finally:
        os.chdir(cwd)
    made = [p for p in tmp_path.rglob("summary.json")]
    assert len(made) == 1 and made[0].parent.parent == tmp_path / "results", made


def test_shipped_worlds_found_from_any_working_directory(tmp_path):
    own = tmp_path / "worlds"
    own.mkdir()
    (own / "__init__.py").write_text("")
    (own / "two-landmarks.toml").write_text(world_text(name="shadow"))
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", "from naoslam.world import load_world; "
                          "print(load_world('two-landmarks').name)"], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert out.stdout.strip() == "two-landmarks", out


def test_non_ascii_world_name_draws_without_warnings(tmp_path):
    import warnings

    from naoslam.plots import drawable, plot_trajectory

    assert drawable("世界 ü") == "\\u4e16\\u754c ü"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plot_trajectory(tmp_path / "t.png", est_poses=np.zeros((2, 3)), title="世界 ü: goal")
    assert (tmp_path / "t.png").stat().st_size > 0


# -- analyze, learn-landmark ------------------------------------------------------------------
def test_analyze_plant_unknown_key_and_bounds(capsys, tmp_path):
    line = usage(capsys, "analyze", "--plant", "foo=1", "--out", str(tmp_path / "a"))
    assert "foo" in line and "drift" in line and "gain" in line
    for spec, key in (("drift=1e9", "drift_m"), ("gain=1e6", "gain"), ("gain=nan", "gain")):
        assert key in usage(capsys, "analyze", "--plant", spec, "--out", str(tmp_path / "a"))
    assert not (tmp_path / "a").exists()


def test_learn_landmark_names_the_image_without_a_blob(capsys, tmp_path):
    import cv2

    good = np.zeros((120, 160, 3), np.uint8)
    good[20:100, 70:90] = (40, 170, 30)
    cv2.imwrite(str(tmp_path / "good.png"), good)
    cv2.imwrite(str(tmp_path / "black.png"), np.zeros((120, 160, 3), np.uint8))
    line = usage(capsys, "learn-landmark", str(tmp_path / "good.png"), str(tmp_path / "black.png"),
                 "--out", str(tmp_path / "p.toml"))
    assert "black.png" in line and "good.png" not in line and "blob" in line
    assert not (tmp_path / "p.toml").exists()


def test_learn_profile_says_which_sample_failed_as_a_field():
    from naoslam.vision import SampleError, learn_profile

    good = np.zeros((120, 160, 3), np.uint8)
    good[20:100, 70:90] = (40, 170, 30)
    with pytest.raises(SampleError) as e:
        learn_profile([good, good, np.zeros_like(good)])
    assert e.value.index == 2 and "blob" in e.value.reason and isinstance(e.value, ValueError)
    with pytest.raises(SampleError) as e:
        learn_profile([good, good], rois=[(70, 20, 20, 80), (150, 100, 20, 40)])
    assert e.value.index == 1 and "not inside" in e.value.reason


def test_learn_landmark_labels_names_the_image_of_a_bad_box(capsys, tmp_path):
    import cv2

    good = np.zeros((120, 160, 3), np.uint8)
    good[20:100, 70:90] = (40, 170, 30)
    (tmp_path / "set").mkdir()
    cv2.imwrite(str(tmp_path / "set" / "a.png"), good)
    cv2.imwrite(str(tmp_path / "set" / "b.png"), np.zeros_like(good))  # its box holds nothing saturated
    (tmp_path / "labels").mkdir()
    box = "0 0.5 0.5 0.2 0.7\n"
    (tmp_path / "labels" / "a.txt").write_text(box)
    (tmp_path / "labels" / "b.txt").write_text(box)
    line = usage(capsys, "learn-landmark", str(tmp_path / "set"), "--labels", str(tmp_path / "labels"),
                 "--out", str(tmp_path / "p.toml"))
    assert "b.png" in line and "a.png" not in line and "box 0" in line
    assert not (tmp_path / "p.toml").exists()


# -- emulate --laser-pty and --qi-url --------------------------------------------------------
def test_laser_pty_refuses_a_file_and_keeps_it(capsys, tmp_path):
    f = tmp_path / "urg"
    f.write_text("mine")
    line = usage(capsys, "emulate", "--laser-pty", str(f))
    assert "--laser-pty" in line and str(f) in line
    assert f.read_text() == "mine" and not f.is_symlink()


def test_laser_pty_missing_folder(capsys):
    line = usage(capsys, "emulate", "--laser-pty", "/no/such/dir/urg")
    assert "--laser-pty" in line and "/no/such/dir" in line


def test_laser_pty_refuses_a_live_link_and_virtual_urg_too(capsys, tmp_path):
    """Another emulator's link (to a pty that exists) is neither re-pointed by the CLI nor by VirtualUrg."""
    from emulator.scip_server import VirtualUrg

    link = tmp_path / "urg"
    with VirtualUrg(lambda: None, link=link) as first:
        target = os.readlink(link)
        line = usage(capsys, "emulate", "--laser-pty", str(link))
        assert target in line and "--laser-pty" in line
        with pytest.raises(FileExistsError, match=target):
            VirtualUrg(lambda: None, link=link)
        assert os.readlink(link) == target == first.path
    assert not link.exists() and not link.is_symlink()
    # A dead emulator's dangling link may be replaced, and is removed again on close.
    os.symlink("/dev/pts/no-such-pty", link)
    with VirtualUrg(lambda: None, link=link) as urg:
        assert os.readlink(link) == urg.path
    assert not link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_qi_url_busy_port(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        line = usage(capsys, "emulate", "--qi-url", f"tcp://127.0.0.1:{port}")
        assert "--qi-url" in line and str(port) in line
    assert "--qi-url" in usage(capsys, "emulate", "--qi-url", "http://x")


def test_hil_server_busy_port_is_an_os_error():
    from emulator.hil import HilServer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        with pytest.raises(OSError, match=f"qi_url tcp://127.0.0.1:{port}"):
            HilServer("two-landmarks", qi_url=f"tcp://127.0.0.1:{port}")


# -- --debug, Ctrl-C ----------------------------------------------------------------------------
def test_debug_shows_the_traceback(capsys, tmp_path):
    assert main(["--debug", "analyze", "--plant", "foo=1", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("naoslam analyze: error:")


def _wait_mapped(pid: int, library: str, timeout_s: float = 60.0) -> None:
    """Wait until process `pid` has loaded `library` (it is then that far into its start-up)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if library in Path(f"/proc/{pid}/maps").read_text():
            return
        time.sleep(0.005)
    raise AssertionError(f"{library} never loaded")


@pytest.mark.parametrize("stage", ["_multiarray_umath", "pybullet"])  # importing numpy; building the emulator
def test_ctrl_c_early_in_run_is_one_line_and_a_summary(tmp_path, stage):
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    # SIGINT's default disposition, as a terminal gives it (a background caller's child inherits it ignored).
    p = subprocess.Popen([sys.executable, "-m", "naoslam", "run", "--quiet", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_mapped(p.pid, stage)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    # PyBullet's own import banner is not ours (issue 13 owns PyBullet's output hygiene).
    lines = [ln for ln in err.strip().splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert len(lines) == 1 and "Traceback" not in err and "interrupted" in lines[0], err
    if stage == "_multiarray_umath":  # while building the parser: no folder chosen yet, none made
        assert not out.exists() or (out / "summary.json").exists()
    if stage == "pybullet" or out.exists():  # the folder was chosen: it says how the run ended
        summary = json.loads((out / "summary.json").read_text())
        assert summary["stop_reason"] == "interrupted" and summary["reached_goal"] is False


# -- --gui where no window can open ----------------------------------------------------------
@pytest.mark.parametrize("display", [None, ":97"])  # unset, and a display no X server answers
def test_gui_without_a_display_is_a_clear_error_not_pybullets_silent_exit(capsys, monkeypatch, tmp_path, display):
    from emulator.bullet import NoDisplay, connect, display_problem

    if display is None:
        monkeypatch.delenv("DISPLAY", raising=False)
    else:
        monkeypatch.setenv("DISPLAY", display)
    assert display_problem() is not None
    with pytest.raises(NoDisplay, match="gui=True: .*(DISPLAY is not set|cannot connect)"):
        connect(gui=True)
    line = usage(capsys, "run", "--gui", "--out", str(tmp_path / "r"))
    assert line.startswith("naoslam run: error: --gui: ")
    assert not (tmp_path / "r" / "summary.json").exists()
