"""The virtual URG-04LX on a pty: its replies byte for byte, and the driver
end to end against it under faults (pty closed, garbage, silent and slow device)."""
from __future__ import annotations

import os
import select
import time

import numpy as np
import pytest

from emulator.scip_server import VirtualUrg, recorded_scan_codes
from naoslam.errors import ConnectionLost, SensorError
from robot_adapter import scip
from robot_adapter.urg import PortLost, ScipTimeout, Urg04lx

CAPTURE = "urg-04lx-capture"


@pytest.fixture(scope="module")
def codes(shared_data):
    return recorded_scan_codes(shared_data / CAPTURE)


@pytest.fixture(scope="module")
def recorded(shared_data):
    records = scip.read_capture(shared_data / CAPTURE / "example_urg_04lx.logr")
    replies, _ = scip.split_replies(b"".join(p for _, p in records))
    return {r.split(b"\n", 1)[0]: r + b"\n\n" for r in replies}


class Host:
    """The host's end of the pty, raw: write a command, read whole replies."""

    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        self.buf = b""

    def ask(self, line: bytes, n_replies: int = 1, timeout: float = 1.0) -> list[bytes]:
        os.write(self.fd, line + b"\n")
        return self.read(n_replies, timeout)

    def read(self, n_replies: int = 1, timeout: float = 1.0) -> list[bytes]:
        end = time.monotonic() + timeout
        out = []
        while len(out) < n_replies and time.monotonic() < end:
            k = self.buf.find(b"\n\n")
            if k >= 0:
                out.append(self.buf[:k + 2])
                self.buf = self.buf[k + 2:]
                continue
            r, _, _ = select.select([self.fd], [], [], 0.05)
            if r:
                self.buf += os.read(self.fd, 65536)
        return out

    def close(self):
        os.close(self.fd)


@pytest.fixture
def served(codes):
    v = VirtualUrg(lambda: (codes, 4242), scan_period_s=0.02)
    h = Host(v.path)
    yield v, h
    h.close()
    v.close()


# ------------------------------------------------------------------ replies
def test_vv_pp_are_the_recorded_bytes(served, recorded):
    v, h = served
    assert h.ask(b"VV") == [recorded[b"VV"]]
    assert h.ask(b"PP") == [recorded[b"PP"]]


def test_ii_has_the_recorded_layout(served, recorded):
    v, h = served
    mine = scip.parse_info(scip.parse_reply(h.ask(b"II")[0]))
    real = scip.parse_info(scip.parse_reply(recorded[b"II"]))
    assert list(mine) == list(real)
    assert mine["LASR"] == "OFF"
    h.ask(b"BM")
    mine = scip.parse_info(scip.parse_reply(h.ask(b"II")[0]))
    assert mine["LASR"] == "ON" and mine["MESM"] == real["MESM"]
    assert int(mine["TIME"], 16) == pytest.approx(v.device_ms(), abs=200)


def test_gd_reply_has_the_recorded_layout(served, recorded, codes):
    v, h = served
    assert h.ask(b"GD0044072501") == [b"GD0044072501\n10Q\n\n"]  # laser off
    assert h.ask(b"BM") == [b"BM\n00P\n\n"]
    assert h.ask(b"BM") == [recorded[b"BM"]]  # 02: already on, as recorded
    mine = h.ask(b"GD0044072501")[0]
    real = recorded[b"GD0044072501"]
    assert [len(x) for x in mine.split(b"\n")] == [len(x) for x in real.split(b"\n")]
    frame = scip.decode_scan(scip.parse_reply(mine))
    np.testing.assert_array_equal(frame.codes, codes)
    assert frame.stamp_ms == 4242


def test_tag_is_echoed(served):
    v, h = served
    assert h.ask(b"QT;abc") == [b"QT;abc\n00P\n\n"]


def test_gs_clips_to_two_characters(served, codes):
    v, h = served
    h.ask(b"BM")
    frame = scip.decode_scan(scip.parse_reply(h.ask(b"GS0044072501")[0]))
    np.testing.assert_array_equal(frame.codes, np.minimum(codes, 4095))


@pytest.mark.parametrize("cmd, status", [
    (b"GD0044080001", "04"),   # end beyond step 768
    (b"GD0725004401", "05"),   # end < start
    (b"GDx044072501", "01"),
    (b"GD00440725x1", "03"),
    (b"GD004407", "0C"),
    (b"MD0044072501x00", "06"),
    (b"MD00440725010x0", "07"),
    (b"XX", "0E"),
    (b"SS123456", "02"),
    (b"SS019200", "03"),
    (b"CR11", "02"),
    (b"SCIP2.0", "0E"),
])
def test_bad_commands_get_the_specified_status(served, cmd, status):
    v, h = served
    h.ask(b"BM")
    reply = scip.parse_reply(h.ask(cmd)[0])
    assert reply.status == status


def test_md_stream_layout_and_qt(served, codes):
    v, h = served
    ack = h.ask(b"MD0044072501003;s")[0]
    assert ack == b"MD0044072501003;s\n00P\n\n"
    frames = [scip.parse_reply(r) for r in h.read(3)]
    assert [f.echo for f in frames] == [b"MD0044072501002;s", b"MD0044072501001;s", b"MD0044072501000;s"]
    assert all(f.status == "99" for f in frames)
    np.testing.assert_array_equal(scip.decode_scan(frames[0]).codes, codes)
    assert not v.laser_on  # a finite request ends with the laser off
    h.ask(b"MD0044072501000")
    assert len(h.read(2)) == 2
    assert h.ask(b"QT", n_replies=1, timeout=1.0)  # QT answered even while streaming
    time.sleep(0.1)
    h.read(10, timeout=0.05)  # frames already in flight
    assert h.read(1, timeout=0.15) == []  # stopped


def test_scip11_boot(codes):
    with VirtualUrg(lambda: codes, scip1_boot=True) as v:
        h = Host(v.path)
        assert h.ask(b"QT") == [b"QT\nE\n\n"]
        assert h.ask(b"SCIP2.0") == [b"SCIP2.0\n0\n\n"]
        assert h.ask(b"QT") == [b"QT\n00P\n\n"]
        h.close()


def test_link_is_made_replaced_and_removed(tmp_path, codes):
    link = tmp_path / "laser"
    v = VirtualUrg(lambda: codes, link=link)
    assert os.path.realpath(link) == os.path.realpath(v.path)
    v.replug()
    assert os.path.realpath(link) == os.path.realpath(v.path)  # the link follows the new pty
    h = Host(str(link))
    assert h.ask(b"QT") == [b"QT\n00P\n\n"]
    h.close()
    v.close()
    assert not link.exists() and not link.is_symlink()


@pytest.mark.parametrize("mode", ["checksum", "garbage", "truncate"])
def test_corrupted_frames_fail_to_decode(served, mode):
    v, h = served
    h.ask(b"BM")
    v.corrupt(1, mode)
    raw = h.ask(b"GD0044072501")[0]
    with pytest.raises(scip.ScipError):
        scip.decode_scan(scip.parse_reply(raw[:-2]))
    good = h.ask(b"GD0044072501")[0]
    assert scip.decode_scan(scip.parse_reply(good)).codes.size == 682


def test_bad_constructor_arguments(codes):
    with pytest.raises(ValueError, match="scan_source"):
        VirtualUrg(None)
    with pytest.raises(ValueError, match="interface"):
        VirtualUrg(lambda: codes, interface="can")
    with pytest.raises(ValueError, match="bitrate"):
        VirtualUrg(lambda: codes, bitrate=1)
    with pytest.raises(ValueError, match="scan_period_s"):
        VirtualUrg(lambda: codes, scan_period_s=float("nan"))
    with VirtualUrg(lambda: codes) as v:
        with pytest.raises(ValueError, match="mode"):
            v.corrupt(1, "fire")


# ------------------------------------------------------------------ driver end to end, with faults
def test_driver_recovers_from_every_kind_of_damaged_gd_reply(codes):
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.3) as urg:
        for mode in ("checksum", "garbage", "truncate", "drop"):
            v.corrupt(1, mode)
            scan = urg.scan()
            np.testing.assert_array_equal(scan.codes, codes)
        assert urg.stats["resync"] == 4


def test_driver_gives_up_after_bounded_retries(codes):
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.3, retries=2) as urg:
        v.corrupt(3, "checksum")
        with pytest.raises(scip.ChecksumError):
            urg.scan()
        assert len(urg.scan()) == 682  # and works again once the line is clean


def test_md_stream_drops_damaged_frames_and_goes_on(codes):
    with VirtualUrg(lambda: codes, scan_period_s=0.02) as v, Urg04lx(v.path, timeout=0.3) as urg:
        urg.start_stream()
        urg.scan()
        v.corrupt(2, "checksum")
        got = [urg.scan_with_meta()[1].stamp_device_ms for _ in range(3)]
        assert urg.stats["bad_frame"] == 2
        assert urg.streaming and len(got) == 3


def test_garbage_injected_between_replies(codes):
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.3) as urg:
        v.inject(b"\x00\xff#garbage\n\nmore;noise\n")
        np.testing.assert_array_equal(urg.scan().codes, codes)
        v.inject(bytes(range(256)) * 4)
        np.testing.assert_array_equal(urg.scan().codes, codes)


def test_silent_device_times_out_within_the_bound(codes):
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.2, retries=1) as urg:
        v.silent = True
        t0 = time.monotonic()
        with pytest.raises(ScipTimeout):
            urg.scan()
        elapsed = time.monotonic() - t0
        # (retries + 1) × (timeout + drain ≤ timeout), plus slack for a loaded machine
        assert elapsed < 2 * (0.2 + 0.2) + 1.0
        v.silent = False
        assert len(urg.scan()) == 682


def test_slow_device_within_the_timeout_is_fine_beyond_it_times_out(codes):
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.3, retries=0) as urg:
        v.reply_delay_s = 0.1
        assert len(urg.scan()) == 682
        v.reply_delay_s = 0.5
        with pytest.raises(ScipTimeout):
            urg.scan()
        v.reply_delay_s = 0.0
        assert len(urg.scan()) == 682  # the late reply is recognised as stale and skipped


def test_silent_md_stream_times_out(codes):
    with VirtualUrg(lambda: codes, scan_period_s=0.02) as v, Urg04lx(v.path, timeout=0.2) as urg:
        urg.start_stream()
        urg.scan()
        v.silent = True
        t0 = time.monotonic()
        with pytest.raises(ScipTimeout):
            urg.scan()
        assert time.monotonic() - t0 < 3.0
        assert not urg.streaming


def test_pty_closed_for_good_raises_connection_lost(codes):
    v = VirtualUrg(lambda: codes)
    urg = Urg04lx(v.path, timeout=0.3, reconnect_s=0.3)
    urg.scan()
    v.hangup()
    t0 = time.monotonic()
    with pytest.raises(PortLost) as ei:
        urg.scan()
    assert isinstance(ei.value, ConnectionLost) and not isinstance(ei.value, SensorError)
    assert time.monotonic() - t0 < 3.0
    urg.close()
    v.close()


def test_pty_closed_and_replugged_at_the_link_reconnects(tmp_path, codes):
    link = tmp_path / "ttyACM0"
    with VirtualUrg(lambda: codes, link=link) as v, \
            Urg04lx(str(link), timeout=0.3, reconnect_s=3.0) as urg:
        urg.scan()
        v.replug()
        scan = urg.scan()
        np.testing.assert_array_equal(scan.codes, codes)
        assert urg.stats["reconnect"] == 1
        assert v.laser_on  # the new session switched the laser on again


def test_replug_during_md_stream_restarts_the_stream(tmp_path, codes):
    link = tmp_path / "ttyACM0"
    with VirtualUrg(lambda: codes, link=link, scan_period_s=0.02) as v, \
            Urg04lx(str(link), timeout=0.3, reconnect_s=3.0) as urg:
        urg.start_stream()
        urg.scan()
        v.replug()
        for _ in range(10):  # frames received before the unplug may still be read first
            meta = urg.scan_with_meta()[1]
            if urg.stats["reconnect"]:
                break
        assert urg.stats["reconnect"] == 1
        meta = urg.scan_with_meta()[1]
        assert meta.command == "MD" and urg.streaming


def test_hangup_mid_reply_is_bounded(codes):
    # The device disappears while a slow reply is due: the read fails, no hang.
    v = VirtualUrg(lambda: codes)
    urg = Urg04lx(v.path, timeout=1.0, reconnect_s=0.0)
    v.reply_delay_s = 0.3
    import threading
    threading.Timer(0.1, v.hangup).start()
    t0 = time.monotonic()
    with pytest.raises((PortLost, ScipTimeout)):
        urg.scan()
    assert time.monotonic() - t0 < 6.0
    urg.close()
    v.close()


def test_command_line_serves_the_recorded_scan(tmp_path, codes):
    import subprocess
    import sys

    link = tmp_path / "laser-pty"
    proc = subprocess.Popen([sys.executable, "-m", "emulator.scip_server", "--link", str(link)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        printed = proc.stdout.readline().split()
        assert printed and printed[-1] == str(link)
        with Urg04lx(str(link), timeout=0.5) as urg:
            np.testing.assert_array_equal(urg.scan().codes, codes)
    finally:
        proc.terminate()
        proc.wait(5)
    assert proc.returncode == 0
    assert not link.is_symlink()  # removed on exit


def test_stream_of_foreign_frames_is_bounded_and_restarted(codes):
    with VirtualUrg(lambda: codes, scan_period_s=0.02) as v, Urg04lx(v.path, timeout=0.3) as urg:
        urg.start_stream()
        urg.scan()
        v._stream["tail"] = b";other"  # frames now answer somebody else's request
        t0 = time.monotonic()
        meta = urg.scan_with_meta()[1]
        assert meta.command == "MD" and urg.stats["stream_restart"] == 1
        assert urg.stats["stale"] >= 5
        assert time.monotonic() - t0 < 3.0


def test_a_bad_scan_source_is_a_status_error_not_a_hang(codes):
    with VirtualUrg(lambda: codes[:100]) as v, Urg04lx(v.path, timeout=0.5) as urg:
        with pytest.raises(scip.StatusError) as ei:
            urg.scan()
        assert ei.value.status == "0A"
        with pytest.raises(scip.StatusError):
            urg.start_stream()
            urg.scan()


def test_unplugged_path_and_link_vanish_until_replug(tmp_path, codes):
    link = tmp_path / "urg"
    with VirtualUrg(lambda: codes, link=link) as v:
        old = v.path
        v.hangup()
        assert not os.path.exists(old) and not link.is_symlink()
        other = VirtualUrg(lambda: codes)  # a pty made meanwhile cannot take the old number
        assert other.path != old
        other.close()
        v.replug()
        assert os.path.realpath(link) == os.path.realpath(v.path) != os.path.realpath(old)


def test_a_different_sensor_at_the_link_after_replug_is_refused(tmp_path, codes):
    from robot_adapter.urg import WrongDevice

    link = tmp_path / "ttyACM0"
    vv_b = tuple((k, "H0999999") if k == "SERI" else (k, val) for k, val in VirtualUrg.__init__.__kwdefaults__["vv"])
    with VirtualUrg(lambda: codes, link=link) as a, Urg04lx(str(link), timeout=0.3, reconnect_s=3.0) as urg:
        urg.scan()
        a.hangup()
        with VirtualUrg(lambda: codes, link=link, vv=vv_b):
            with pytest.raises(WrongDevice, match="H0999999"):
                urg.scan()
        a.replug()  # the right sensor comes back
        np.testing.assert_array_equal(urg.scan().codes, codes)
        assert urg.info().serial_number == "H0706400"
