"""One child-process helper: typed error transport, start/stop timeouts, kills, crash reports."""

from __future__ import annotations

import signal
import time

import pytest

from server.autonomy.errors import EuropaNavError
from server.childproc import (
    Child,
    ChildCrashed,
    ChildFailed,
    ChildTimeout,
    Event,
    Result,
    describe_exit,
    run_in_child,
)
from tests.childproc import targets


def test_a_child_returns_its_answer_and_streams_events_first() -> None:
    assert run_in_child(targets.double, 21.0, timeout_s=60.0) == 42.0
    child = Child(targets.stream, (3,), name="streamer")
    child.start()
    msgs = list(child.messages())
    assert msgs == [Event({"i": 0}), Event({"i": 1}), Event({"i": 2}), Result("done")]
    assert child.join() == 0 and not child.killed
    child.close()


def test_a_typed_error_comes_back_as_the_same_type_with_its_message(caplog) -> None:
    with pytest.raises(targets.TargetError, match="^the goal is off the map$"):
        run_in_child(targets.raise_typed, "the goal is off the map", timeout_s=60.0,
                     reraise=(ValueError,))
    # a class outside the allowed bases arrives as ChildFailed naming the type; the
    # traceback goes to the log only, never into the message
    with caplog.at_level("WARNING", logger="server.childproc"), \
            pytest.raises(ChildFailed) as info:
        run_in_child(targets.raise_typed, "bad", timeout_s=60.0, reraise=(EuropaNavError,))
    assert str(info.value) == "TargetError: bad"
    assert info.value.type_name == "TargetError"
    assert "Traceback" not in str(info.value) and "raise TargetError" in info.value.traceback
    assert "raise TargetError(message)" in caplog.text
    with pytest.raises(ChildFailed, match="^KeyError: 'no such key'$"):
        run_in_child(targets.raise_key_error, timeout_s=60.0, reraise=(ValueError,))


def test_an_answer_that_cannot_be_pickled_is_a_failure_not_a_hang() -> None:
    with pytest.raises(ChildFailed, match="refuses to be pickled"):
        run_in_child(targets.return_unpicklable, timeout_s=60.0)


@pytest.mark.parametrize(("target", "code", "words"), [
    (targets.exit_one, 1, "exit code 1)"),
    (targets.segfault, -signal.SIGSEGV, "killed by signal 11 (SIGSEGV)"),
])
def test_a_child_that_dies_without_answering_is_reported_as_crashed(target, code, words) -> None:
    with pytest.raises(ChildCrashed) as info:
        run_in_child(target, name="planner worker", timeout_s=60.0)
    assert info.value.exitcode == code
    assert str(info.value).startswith("the planner worker process ended without an answer")
    assert words in str(info.value)


def test_a_child_that_hangs_at_start_is_killed_after_the_start_timeout() -> None:
    child = Child(targets.arg_ignored, (targets.SleepOnUnpickle(),), start_timeout_s=2.0)
    t0 = time.monotonic()
    child.start()
    with pytest.raises(ChildTimeout, match="did not start within 2 s; it was killed"):
        child.recv()
    assert time.monotonic() - t0 < 2.0 + 6.0
    assert child.killed and not child.is_alive() and child.exitcode == -signal.SIGKILL
    child.close()


def test_a_child_that_ignores_stop_is_killed_after_its_grace() -> None:
    child = Child(targets.deaf_sleeper, grace_s=1.0)
    child.start()
    assert child.recv(60.0) == Event("sleeping")
    t0 = time.monotonic()
    code = child.stop()
    waited = time.monotonic() - t0
    assert code == -signal.SIGKILL and child.killed
    assert 1.0 <= waited < 1.0 + 5.0
    child.close()


def test_a_child_that_obeys_stop_ends_cleanly_within_its_grace() -> None:
    child = Child(targets.obedient_sleeper, grace_s=30.0)
    child.start()
    assert child.recv(60.0) == Event("sleeping")
    t0 = time.monotonic()
    assert child.stop() == 0
    assert not child.killed and time.monotonic() - t0 < 10.0
    child.close()


def test_a_child_that_gives_no_answer_in_time_is_killed() -> None:
    child = Child(targets.deaf_sleeper)
    child.start()
    with pytest.raises(ChildTimeout, match="gave no answer within 1 s"):
        child.result(1.0)  # the Event arrives, the Result never does
    assert child.killed and child.exitcode == -signal.SIGKILL
    child.close()


def test_a_serving_child_answers_many_calls_and_survives_a_failing_one() -> None:
    child = Child(targets.squares, reraise=(ValueError,))
    child.start()
    assert child.call(3, 60.0) == 9.0
    with pytest.raises(targets.TargetError, match="cannot square 'x'"):
        child.call("x", 60.0)
    assert child.call(4.0, 60.0) == 16.0
    assert child.stop() == 0 and not child.killed
    with pytest.raises(ChildCrashed):
        child.call(5, 60.0)  # it is gone now
    child.close()


def test_bad_arguments_are_refused_early() -> None:
    with pytest.raises(ValueError, match="start method must be one of"):
        Child(targets.double, (1.0,), start_method="fork")
    with pytest.raises(ValueError, match="start_timeout_s must be > 0"):
        Child(targets.double, (1.0,), start_timeout_s=0.0)


def test_exit_codes_are_described_for_people() -> None:
    assert describe_exit(0) == "exit code 0"
    assert describe_exit(-9) == "exit code -9, killed by signal 9 (SIGKILL)"
    assert describe_exit(None) == "still running"
