"""Hold a CPU wake-up latency request (Linux PM QoS) while the lockstep loop runs.

A lockstep tick in three processes is a chain of eight DDS writes, each waking a process
that sleeps on the other core. An idle core enters a C-state (on a VM: the vCPU halts and the
hypervisor deschedules it), so each wake-up pays the exit latency: on the 2-vCPU machine of
``benchmarks/RESULTS_pipeline.md`` (cpuidle driver ``haltpoll``, halt polling off) the
simulator's first message of a tick reached the gait-phase node ~250 us after it was sent.
Writing a latency bound to ``/dev/cpu_dma_latency`` asks the kernel's cpuidle governor to use
only idle states that wake within the bound: with 0 the idle cores poll, and the 3-process
loop ran ~40 % faster (steady real-time factor, medians of 3: 0.83 -> 1.18).

The request is the kernel's standard interface (``Documentation/power/pm_qos_interface``,
what ``tuned``'s latency-performance profile and ``cyclictest`` use): it holds while the file
descriptor stays open and ends when it is closed, so it also ends when the process dies, however
it dies. The price: idle cores spin (full power, on a VM full host CPU) while it is held. Opening
the device needs root or write access to it (a udev rule). No rclpy here.
"""

from __future__ import annotations

import os
import struct

#: the PM QoS device of the CPU wake-up latency bound
DEVICE = '/dev/cpu_dma_latency'
#: largest bound accepted [us]: the kernel's own "no constraint" default is 2e9 us
MAX_LATENCY_US = 1_000_000


class CpuLatencyError(RuntimeError):
    """The request could not be made; the text is one line naming the device and the cause."""


def _check_latency(latency_us: int) -> int:
    if isinstance(latency_us, bool) or not isinstance(latency_us, int):
        raise CpuLatencyError(f'CPU latency bound {latency_us!r} is not an integer [us]')
    if not 0 <= latency_us <= MAX_LATENCY_US:
        raise CpuLatencyError(f'CPU latency bound {latency_us} us is outside '
                              f'[0, {MAX_LATENCY_US}] us')
    return latency_us


class CpuLatencyRequest:
    """A held PM QoS request: every core wakes within ``latency_us`` [us] until
    :meth:`release` (or garbage collection, or the end of the process).

    Parameters
    ----------
    latency_us : int
        Largest wake-up latency the idle cores may have [us]; 0 keeps them polling.
    device : str, optional
        The PM QoS device, :data:`DEVICE` by default (a test gives a plain file).

    Raises
    ------
    CpuLatencyError
        ``latency_us`` out of range, or the device cannot be opened or written
        (permission, no such device).
    """

    def __init__(self, latency_us: int, device: str | None = None) -> None:
        self._fd: int | None = None   # first: __del__ runs even when __init__ raises
        self.latency_us = _check_latency(latency_us)
        device = DEVICE if device is None else device   # looked up now: a test may move it
        self.device = device
        try:
            fd = os.open(device, os.O_WRONLY)
        except OSError as exc:
            raise CpuLatencyError(_open_error(device, exc)) from None
        try:
            # a signed 32-bit value in native byte order (the ASCII hex form needs a 10-byte
            # write; the binary one works on every kernel with the device)
            os.write(fd, struct.pack('=i', self.latency_us))
        except OSError as exc:
            os.close(fd)
            raise CpuLatencyError(f'cannot write the CPU latency bound to {device}: '
                                  f'{exc.strerror or exc}') from None
        self._fd = fd

    @property
    def held(self) -> bool:
        """Whether the request is still in force."""
        return self._fd is not None

    def release(self) -> None:
        """End the request (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)

    def __enter__(self) -> CpuLatencyRequest:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.release()

    def __del__(self) -> None:
        self.release()


def _open_error(device: str, exc: OSError) -> str:
    reason = exc.strerror or str(exc)
    hint = ''
    if isinstance(exc, PermissionError):
        hint = ' (needs root, or write access to it through a udev rule)'
    elif isinstance(exc, FileNotFoundError):
        hint = ' (no PM QoS device: not Linux, or a container without /dev access)'
    return f'cannot request a CPU wake-up latency bound: {device}: {reason}{hint}'


def current_latency_us(device: str | None = None) -> int:
    """The bound in force now, over every process's request [us] (the kernel's default,
    2e9, when nobody holds one). OSError if the device cannot be read."""
    device = DEVICE if device is None else device
    with open(device, 'rb') as fh:
        data = fh.read(4)
    if len(data) != 4:
        raise OSError(f'{device}: read {len(data)} bytes, expected 4')
    return int(struct.unpack('=i', data)[0])
