#!/usr/bin/env python3
"""Watch a live `poise plant` from Python, through iceoryx2 shared memory.

Reads `poise/<namespace>/state` with the PyPI `iceoryx2` package (0.10), using
the ctypes layout documented field by field in crates/ipc/LAYOUT.md, and prints
the state every `--every` ticks until the run ends (or `--count` states).

    pip install iceoryx2==0.10.0
    poise plant --pace 1 &          # lockstep at real-time speed, to watch
    poise controller &
    python3 crates/ipc/examples/watch_state.py --namespace default

It only subscribes: it never writes to the plant or the controller.
"""

import argparse
import ctypes
import sys
import time

import iceoryx2 as iox2

MAX_AXES = 2
MAX_DOF = 64
STATE_END = 1 << 1
STATE_FALLBACK_SEEN = 1 << 2


class AxisState(ctypes.Structure):
    _fields_ = [
        ("x", ctypes.c_double),
        ("xd", ctypes.c_double),
        ("xdd", ctypes.c_double),
        ("p", ctypes.c_double),
    ]


class PlantState(ctypes.Structure):
    """LAYOUT.md `PlantState`, 1144 bytes."""

    _fields_ = [
        ("run_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("t", ctypes.c_double),
        ("sent_ns", ctypes.c_uint64),
        ("flags", ctypes.c_uint32),
        ("axis_count", ctypes.c_uint32),
        ("axes", AxisState * MAX_AXES),
        ("nq", ctypes.c_uint32),
        ("nv", ctypes.c_uint32),
        ("q", ctypes.c_double * MAX_DOF),
        ("v", ctypes.c_double * MAX_DOF),
    ]

    @staticmethod
    def type_name() -> str:
        return "poise::PlantState"


def check_layout() -> None:
    """The offsets of LAYOUT.md (and of tests/layout.rs)."""
    assert ctypes.sizeof(AxisState) == 32
    assert ctypes.sizeof(PlantState) == 1144, ctypes.sizeof(PlantState)
    expected = {"run_id": 0, "seq": 8, "tick": 16, "t": 24, "sent_ns": 32, "flags": 40,
                "axis_count": 44, "axes": 48, "nq": 112, "nv": 116, "q": 120, "v": 632}
    for name, offset in expected.items():
        assert getattr(PlantState, name).offset == offset, name


def open_state(node, namespace: str, timeout: float):
    """Opens the plant's state service, waiting for a plant to create it."""
    name = iox2.ServiceName.new(f"poise/{namespace}/state")
    deadline = time.monotonic() + timeout
    while True:
        try:
            return (node.service_builder(name)
                    .publish_subscribe(PlantState)
                    .history_size(1)
                    .subscriber_max_buffer_size(4)
                    .open())
        except iox2.PublishSubscribeOpenError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--namespace", default="default")
    parser.add_argument("--every", type=int, default=50, help="print every N-th tick")
    parser.add_argument("--count", type=int, default=0, help="stop after N states (0: at the end of the run)")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for a plant")
    args = parser.parse_args()

    check_layout()
    iox2.set_log_level(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    subscriber = open_state(node, args.namespace, args.timeout).subscriber_builder().create()

    seen = 0
    last_seq = 0
    quiet_since = time.monotonic()
    while True:
        sample = subscriber.receive()
        if sample is None:
            if time.monotonic() - quiet_since > args.timeout:
                print("no state for", args.timeout, "s; giving up", file=sys.stderr)
                return 1
            time.sleep(0.002)
            continue
        quiet_since = time.monotonic()
        s = sample.payload().contents
        if s.seq <= last_seq and seen:
            continue  # the history sample again, or an old one
        last_seq = s.seq
        seen += 1
        age_us = (time.monotonic_ns() - s.sent_ns) / 1e3
        if s.tick % args.every == 0 or s.flags & STATE_END:
            axes = "  ".join(
                f"{'xy'[i]}: x={s.axes[i].x:+.4f} xd={s.axes[i].xd:+.4f} p={s.axes[i].p:+.4f}"
                for i in range(min(s.axis_count, MAX_AXES)))
            fallback = " [fallback seen]" if s.flags & STATE_FALLBACK_SEEN else ""
            print(f"t={s.t:6.2f} s tick={s.tick:5d} seq={s.seq:5d} {axes}  age={age_us:.0f} us{fallback}",
                  flush=True)
        if s.flags & STATE_END:
            print(f"run ended after {s.tick} ticks; {seen} states seen")
            return 0
        if args.count and seen >= args.count:
            return 0


if __name__ == "__main__":
    sys.exit(main())
