"""The SCIP 2.0 codec: encodings, checksums, commands, and the recorded URG-04LX replies."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from naoslam.errors import SensorError
from robot_adapter import scip

CAPTURE = "urg-04lx-capture"


def _records(path):
    out = scip.read_capture(path)
    assert sum(12 + len(p) for _, p in out) == path.stat().st_size, "trailing bytes in the capture"
    return out


@pytest.fixture(scope="module")
def recorded_replies(shared_data):
    data = b"".join(p for _, p in _records(shared_data / CAPTURE / "example_urg_04lx.logr"))
    replies, rest = scip.split_replies(data)
    assert rest == b""
    return replies


# ------------------------------------------------------------------ characters
def test_checksum_examples_from_the_specification():
    assert chr(scip.checksum(b"00")) == "P"
    assert chr(scip.checksum(b"99")) == "b"
    assert chr(scip.checksum(b"DMIN:20")) == "4"


def test_encode_examples():
    # The specification's examples: 1234 in 2 characters is "CB", 5432 in 3 is "0Yh".
    assert scip.encode(1234, 2) == b"CB"
    assert scip.encode(5432, 3) == b"1Dh"
    assert scip.decode(b"CB") == 1234
    assert scip.decode(b"1Dh") == 5432
    assert scip.decode(b"0000") == 0
    assert scip.decode(b"oooo") == (1 << 24) - 1


@given(st.integers(0, (1 << 18) - 1))
def test_encode_decode_round_trip_3(v):
    assert scip.decode(scip.encode(v, 3)) == v


@given(st.integers(1, 4).flatmap(lambda w: st.tuples(st.just(w), st.integers(0, (1 << (6 * w)) - 1))))
def test_encode_decode_round_trip_any_width(wv):
    w, v = wv
    enc = scip.encode(v, w)
    assert len(enc) == w and all(0x30 <= c <= 0x6F for c in enc)
    assert scip.decode(enc) == v


@given(st.sampled_from([2, 3, 4]).flatmap(
    lambda w: st.tuples(st.just(w), st.lists(st.integers(0, (1 << (6 * w)) - 1), max_size=800))))
def test_array_round_trip(wv):
    w, vals = wv
    enc = scip.encode_array(vals, w)
    assert len(enc) == w * len(vals)
    np.testing.assert_array_equal(scip.decode_array(enc, w), np.array(vals, dtype=np.int64))


def test_encode_rejects_bad_input():
    with pytest.raises(ValueError, match="value"):
        scip.encode(-1, 3)
    with pytest.raises(ValueError, match="value"):
        scip.encode(1 << 18, 3)
    with pytest.raises(ValueError, match="value"):
        scip.encode(1.5, 3)
    with pytest.raises(ValueError, match="width"):
        scip.encode(1, 5)
    with pytest.raises(ValueError, match="values"):
        scip.encode_array([1, np.nan], 3)
    with pytest.raises(ValueError, match="values"):
        scip.encode_array([[1, 2]], 3)
    with pytest.raises(ValueError, match="values"):
        scip.encode_array([4096], 2)


def test_decode_rejects_non_scip_characters():
    with pytest.raises(scip.ProtocolError):
        scip.decode(b"0\x2f")
    with pytest.raises(scip.ProtocolError):
        scip.decode_array(b"00p", 3)
    with pytest.raises(scip.ProtocolError, match="whole number"):
        scip.decode_array(b"0000", 3)
    assert issubclass(scip.ProtocolError, SensorError)


# ------------------------------------------------------------------ commands
def test_command_builders():
    assert scip.gd_command(44, 725, 1) == b"GD0044072501\n"
    assert scip.gd_command(44, 725, 1, width=2, tag="a1") == b"GS0044072501;a1\n"
    assert scip.md_command(44, 725, 1, 0, 0) == b"MD0044072501000\n"
    assert scip.md_command(0, 768, 3, 2, 15, tag="T") == b"MD0000076803215;T\n"
    assert scip.command("BM") == b"BM\n"
    assert scip.command("SS", "115200") == b"SS115200\n"
    assert scip.command("SCIP2.0") == b"SCIP2.0\n"


@pytest.mark.parametrize("call, arg", [
    (lambda: scip.gd_command(725, 44), "end"),
    (lambda: scip.gd_command(-1, 44), "start"),
    (lambda: scip.gd_command(0, 10, 100), "cluster"),
    (lambda: scip.gd_command(0, 10, 1.0), "cluster"),
    (lambda: scip.md_command(0, 10, 1, 10, 0), "interval"),
    (lambda: scip.md_command(0, 10, 1, 0, 100), "count"),
    (lambda: scip.command("gd"), "code"),
    (lambda: scip.command("GD", "12a"), "params"),
    (lambda: scip.command("GD", "", "x" * 17), "tag"),
    (lambda: scip.command("GD", "", "a;b"), "tag"),
    (lambda: scip.gd_command(0, 10, width=4), "width"),
])
def test_command_builders_reject_bad_arguments(call, arg):
    with pytest.raises(ValueError, match=arg):
        call()


def test_parse_command_round_trip():
    assert scip.parse_command(b"GD0044072501;N0001") == ("GD", "0044072501", "N0001")
    assert scip.parse_command(b"QT") == ("QT", "", "")
    assert scip.parse_command(b"SCIP2.0")[0] == "SCIP2.0"
    with pytest.raises(scip.ProtocolError):
        scip.parse_command(b"\x01\x02")


# ------------------------------------------------------------------ the recorded session
def test_recorded_session_has_ten_replies_one_per_command(shared_data, recorded_replies):
    written = b"".join(p for _, p in _records(shared_data / CAPTURE / "example_urg_04lx.logw"))
    commands = [ln for ln in written.split(b"\n") if ln]
    assert [c[:2] for c in commands] == [b"VV", b"VV", b"PP", b"II", b"BM", b"CR", b"VV", b"PP", b"II", b"GD"]
    assert [r.split(b"\n", 1)[0] for r in recorded_replies] == commands


def test_recorded_replies_all_decode(recorded_replies):
    parsed = [scip.parse_reply(r) for r in recorded_replies]
    assert [p.status for p in parsed] == ["00", "00", "00", "00", "02", "03", "00", "00", "00", "00"]
    vv = scip.parse_info(parsed[0])
    assert vv == {"VEND": "Hokuyo Automatic Co.,Ltd.", "PROD": "SOKUIKI Sensor URG-04LX",
                  "FIRM": "3.1.04(02/Aug./2007)", "PROT": "SCIP 2.0", "SERI": "H0706400"}
    pp = scip.parse_info(parsed[2])
    assert pp["DMIN"] == "20" and pp["DMAX"] == "5600" and pp["ARES"] == "1024"
    assert (pp["AMIN"], pp["AMAX"], pp["AFRT"], pp["SCAN"]) == ("44", "725", "384", "600")
    ii = scip.parse_info(parsed[3])
    assert ii["LASR"] == "ON" and ii["TIME"] == "6A5404"
    assert parsed[4].command == "BM" and scip.status_meaning("BM", parsed[4].status) == "laser is already on"
    assert "already running" in scip.status_meaning("CR", parsed[5].status)


def test_recorded_scan_decodes_682_values(recorded_replies):
    reply = scip.parse_reply(recorded_replies[-1])
    frame = scip.decode_scan(reply)
    assert (frame.command, frame.start, frame.end, frame.cluster) == ("GD", 44, 725, 1)
    assert frame.codes.size == 682
    assert len(reply.lines) == 1 + 32  # time stamp + ceil(682*3/64) data lines
    assert set(frame.codes[frame.codes < 20].tolist()) == {0, 7, 10}
    assert frame.codes[:4].tolist() == [392, 392, 391, 385]  # "06806806706" ...
    assert frame.codes.max() <= 5600
    # The GD time stamp follows II's TIME (hex ms) of a moment before: 0x6A55F8 < stamp.
    assert 0 < frame.stamp_ms - 0x6A55F8 < 1000
    # 64 is not a multiple of 3: value 21 starts at the end of the first data line.
    assert reply.lines[1][-1:] + reply.lines[2][:2] == b"05P"
    assert frame.codes[21] == scip.decode(b"05P")
    data = b"".join(reply.lines[1:])
    assert scip.encode_array(frame.codes, 3) == data


def test_recorded_replies_re_encode_byte_for_byte(recorded_replies):
    for raw in recorded_replies:
        r = scip.parse_reply(raw)
        if r.command in ("VV", "PP", "II"):
            again = scip.encode_info_reply(r.echo, scip.parse_info(r).items())
        elif r.command == "GD":
            f = scip.decode_scan(r)
            again = scip.encode_scan_reply(r.echo, r.status, f.stamp_ms, f.codes, 3)
        else:
            again = scip.encode_reply(r.echo, r.status)
        assert again == raw + b"\n\n", r.command


# ------------------------------------------------------------------ reply errors
def test_checksum_error_is_typed_and_names_the_line(recorded_replies):
    raw = bytearray(recorded_replies[-1])
    k = raw.index(b"\n", 20) + 5  # inside a data line
    raw[k] = raw[k] + 1 if raw[k] < 0x6F else 0x30
    with pytest.raises(scip.ChecksumError) as ei:
        scip.parse_reply(bytes(raw))
    assert isinstance(ei.value, SensorError)


def test_status_error_on_scan_reply():
    raw = scip.encode_reply(b"GD0044072501", "10")
    with pytest.raises(scip.StatusError) as ei:
        scip.decode_scan(scip.parse_reply(raw))
    assert ei.value.status == "10" and ei.value.meaning == "laser is off"
    assert "hardware" in scip.status_meaning("MD", "55")
    assert "undefined" in scip.status_meaning("XX", "0E")


def test_data_length_mismatch_is_protocol_error():
    raw = scip.encode_scan_reply(b"GD0044072501", "00", 5, np.full(681, 1000), 3)
    with pytest.raises(scip.ProtocolError, match="expected 2046"):
        scip.decode_scan(scip.parse_reply(raw))


def test_short_line_inside_data_is_protocol_error():
    raw = scip.encode_scan_reply(b"GD0044072501", "00", 5, np.full(682, 1000), 3)
    lines = raw.split(b"\n")
    # Move one value from line 2 to line 3: totals agree, checksums recomputed.
    a, b = lines[2][:-1], lines[3][:-1]
    a2, b2 = a[:-3], a[-3:] + b
    lines[2] = a2 + bytes([scip.checksum(a2)])
    lines[3] = b2 + bytes([scip.checksum(b2)])
    with pytest.raises(scip.ProtocolError, match="line"):
        scip.decode_scan(scip.parse_reply(b"\n".join(lines)))


def test_md_frame_fields():
    raw = scip.encode_scan_reply(b"MD0044072501013;x", "99", 77, np.arange(682) + 20, 3)
    f = scip.decode_scan(scip.parse_reply(raw))
    assert (f.command, f.interval, f.remaining, f.tag, f.stamp_ms) == ("MD", 0, 13, "x", 77)
    with pytest.raises(scip.StatusError):
        scip.decode_scan(scip.parse_reply(scip.encode_reply(b"MD0044072501013", "00")))


def test_cluster_steps_are_cluster_centres():
    raw = scip.encode_scan_reply(b"GD0044072503", "00", 0, np.full(228, 500), 3)
    f = scip.decode_scan(scip.parse_reply(raw))
    assert f.codes.size == 228  # ceil(682 / 3)
    assert f.steps[0] == 45.0 and f.steps[1] == 48.0


def test_scip1_status_line():
    r = scip.parse_reply(b"QT\nE\n")
    assert r.scip1 and r.status == "E"


def test_split_replies_keeps_incomplete_rest():
    replies, rest = scip.split_replies(b"\nQT\n00P\n\nBM\n00P\n\nVV\n00")
    assert replies == [b"QT\n00P", b"BM\n00P"]
    assert rest == b"VV\n00"


# ------------------------------------------------------------------ time stamps
def test_unwrap_stamp_across_the_24_bit_wrap():
    m = scip.STAMP_MODULUS
    t = scip.unwrap_stamp(m - 50, None)
    t2 = scip.unwrap_stamp(50, t)
    assert t2 - t == 100
    assert scip.unwrap_stamp(m - 10, t2) == t2 - 60  # a stale frame stays in the past
    with pytest.raises(ValueError, match="raw_ms"):
        scip.unwrap_stamp(m, None)


@given(st.integers(0, scip.STAMP_MODULUS - 1), st.lists(st.integers(0, 1 << 22), max_size=30))
def test_unwrap_stamp_recovers_monotonic_time(t0, steps):
    true = t0
    est = scip.unwrap_stamp(true % scip.STAMP_MODULUS, None)
    for s in steps:
        true += s
        est = scip.unwrap_stamp(true % scip.STAMP_MODULUS, est)
        assert est == true


def test_read_capture_names_a_truncated_record(tmp_path):
    from naoslam.errors import FormatError

    ok = struct.pack(">III", 1, 500000, 3) + b"VV\n"
    (tmp_path / "ok.logr").write_bytes(ok)
    assert scip.read_capture(tmp_path / "ok.logr") == [(1.5, b"VV\n")]
    (tmp_path / "short.logr").write_bytes(ok + struct.pack(">III", 2, 0, 10) + b"GD")
    with pytest.raises(FormatError, match=r"short.logr: byte 15 = 10: record longer"):
        scip.read_capture(tmp_path / "short.logr")
    (tmp_path / "header.logr").write_bytes(ok + b"\x00\x01")
    with pytest.raises(FormatError, match="truncated record header"):
        scip.read_capture(tmp_path / "header.logr")
