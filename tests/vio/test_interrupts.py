"""Sections that Ctrl-C and SIGTERM may not cut in half."""

import os
import signal

import pytest

from mdvio.vio.interrupts import interrupts_deferred, raise_interrupt


@pytest.fixture
def sigterm_interrupts():
    previous = signal.signal(signal.SIGTERM, raise_interrupt)
    yield
    signal.signal(signal.SIGTERM, previous)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_is_raised_once_the_block_is_done(sig, sigterm_interrupts):
    done = []
    with pytest.raises(KeyboardInterrupt), interrupts_deferred():
        os.kill(os.getpid(), sig)
        done.append("after the signal")
    assert done == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is raise_interrupt


def test_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as under nohup or a background job
    try:
        with interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_no_signal_no_interrupt(sigterm_interrupts):
    with interrupts_deferred():
        value = 1
    assert value == 1 and signal.getsignal(signal.SIGTERM) is raise_interrupt
