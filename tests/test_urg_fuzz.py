"""Fuzzing the decoder and the driver: corruption, truncation and insertion never
crash or hang; the result is a valid scan or a typed error, and a single damaged
byte never yields a wrong scan."""
from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emulator.scip_server import VirtualUrg, recorded_scan_codes
from naoslam.errors import SensorError
from robot_adapter import scip
from robot_adapter.urg import ScipTimeout, Urg04lx

CAPTURE = "urg-04lx-capture"


def _recorded_gd(capture_dir) -> bytes:
    records = scip.read_capture(capture_dir / "example_urg_04lx.logr")
    replies, _ = scip.split_replies(b"".join(p for _, p in records))
    return [r for r in replies if r.startswith(b"GD")][0] + b"\n\n"


@pytest.fixture(scope="module")
def gd_reply(shared_data):
    return _recorded_gd(shared_data / CAPTURE)


@pytest.fixture(scope="module")
def gd_codes(gd_reply):
    return scip.decode_scan(scip.parse_reply(gd_reply)).codes


def decode_stream(data: bytes):
    """What the driver's reader does with a byte stream: cut, parse, decode.
    Returns the frames decoded; raises only ScipError subclasses."""
    replies, _ = scip.split_replies(data)
    return [scip.decode_scan(scip.parse_reply(r)) for r in replies]


def _check_frame(f):
    assert f.codes.dtype == np.int64 and f.codes.ndim == 1
    assert f.codes.size == -(-(f.end - f.start + 1) // max(f.cluster, 1))
    assert np.all(f.codes >= 0) and 0 <= f.stamp_ms < scip.STAMP_MODULUS


# ------------------------------------------------------------------ one damaged byte: never a wrong scan
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_one_damaged_byte_gives_an_error_or_the_true_scan(gd_reply, gd_codes, data):
    n = len(gd_reply) - 2  # keep the terminator so a reply is still delimited
    kind = data.draw(st.sampled_from(["substitute", "insert", "delete"]))
    k = data.draw(st.integers(0, n - 1))
    b = data.draw(st.integers(0, 255))
    buf = bytearray(gd_reply)
    if kind == "substitute":
        if buf[k] == b:
            return
        buf[k] = b
    elif kind == "insert":
        buf.insert(k, b)
    else:
        del buf[k]
    try:
        frames = decode_stream(bytes(buf))
    except scip.ScipError:
        return
    for f in frames:
        _check_frame(f)
        # Whatever was accepted must be the scan the sensor sent.
        np.testing.assert_array_equal(f.codes, gd_codes)


# ------------------------------------------------------------------ arbitrary damage: valid or typed
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_corruption_truncation_insertion_never_crash(gd_reply, data):
    buf = bytearray(gd_reply)
    for _ in range(data.draw(st.integers(1, 8))):
        op = data.draw(st.sampled_from(["flip", "insert", "delete", "truncate", "splice"]))
        if not buf:
            break
        k = data.draw(st.integers(0, len(buf) - 1))
        if op == "flip":
            buf[k] ^= 1 << data.draw(st.integers(0, 7))
        elif op == "insert":
            buf[k:k] = data.draw(st.binary(min_size=1, max_size=40))
        elif op == "delete":
            del buf[k:k + data.draw(st.integers(1, 70))]
        elif op == "truncate":
            del buf[k:]
        else:
            buf[k:k] = b"\n\n" + gd_reply[: data.draw(st.integers(0, len(gd_reply)))]
    try:
        frames = decode_stream(bytes(buf))
    except scip.ScipError as e:
        assert isinstance(e, SensorError)
        return
    for f in frames:
        _check_frame(f)


@given(st.binary(max_size=3000))
@settings(max_examples=200, deadline=None)
def test_arbitrary_bytes_are_a_typed_error_or_nothing(blob):
    try:
        for f in decode_stream(blob):
            _check_frame(f)
    except scip.ScipError:
        pass


# ------------------------------------------------------------------ 10,000 fuzzed frames
def test_ten_thousand_fuzzed_frames_no_crash_no_hang(gd_reply, gd_codes):
    rng = np.random.default_rng(2017)
    base = np.frombuffer(gd_reply, dtype=np.uint8)
    outcomes = {"error": 0, "incomplete": 0, "true": 0, "other": 0}
    t0 = time.monotonic()
    for i in range(10_000):
        buf = base.copy()
        n_mut = int(rng.integers(1, 6))
        for _ in range(n_mut):
            if buf.size == 0:
                break
            op = int(rng.choice(4, p=[0.4, 0.3, 0.2, 0.1]))
            k = int(rng.integers(0, buf.size))
            if op == 0:  # substitute a byte
                buf[k] = rng.integers(0, 256)
            elif op == 1:  # insert a few bytes
                buf = np.insert(buf, k, rng.integers(0, 256, size=int(rng.integers(1, 8))).astype(np.uint8))
            elif op == 2:  # delete a run
                buf = np.delete(buf, np.arange(k, min(buf.size, k + int(rng.integers(1, 20)))))
            else:  # cut short, then the blank line that ends the next reply
                buf = np.concatenate([buf[:k], np.frombuffer(b"\n\n", dtype=np.uint8)])
        try:
            frames = decode_stream(buf.tobytes())
        except scip.ScipError:
            outcomes["error"] += 1
            continue
        if not frames:
            outcomes["incomplete"] += 1  # no terminator left: the driver's read times out
            continue
        for f in frames:
            _check_frame(f)
            outcomes["true" if np.array_equal(f.codes, gd_codes) else "other"] += 1
    elapsed = time.monotonic() - t0
    assert sum(outcomes.values()) >= 10_000
    # Several independent mutations can, rarely, pass the 6-bit checksums.
    assert outcomes["other"] < 50, outcomes
    assert outcomes["error"] > 9_000 and outcomes["incomplete"] < 500, outcomes
    assert elapsed < 60.0  # a guard against a hang, not a speed assertion


# ------------------------------------------------------------------ the driver under random faults
def test_driver_under_random_faults_returns_valid_scans_or_typed_errors(shared_data):
    codes = recorded_scan_codes(shared_data / CAPTURE)
    rng = np.random.default_rng(6)
    with VirtualUrg(lambda: codes) as v, Urg04lx(v.path, timeout=0.15, retries=2) as urg:
        good = typed = 0
        t0 = time.monotonic()
        for i in range(40):
            r = rng.random()
            if r < 0.3:
                v.corrupt(int(rng.integers(1, 4)), str(rng.choice(["checksum", "garbage", "truncate", "drop"])))
            elif r < 0.4:
                v.inject(rng.integers(0, 256, size=int(rng.integers(1, 300))).astype(np.uint8).tobytes())
            try:
                scan = urg.scan()
            except (SensorError, ScipTimeout):
                typed += 1
                continue
            assert len(scan) == 682
            np.testing.assert_array_equal(scan.codes, codes)
            good += 1
        assert good + typed == 40 and good >= 30
        assert time.monotonic() - t0 < 40.0
