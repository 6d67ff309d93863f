"""Tests of the FMI 2.0 C runtime's FMU state on the fixture model: get, set, serialize, and corrupt states refused."""

import sys

import numpy as np
import pytest

from runtime_helpers import F_CONST, F_RAMP, H0, VR, co_simulate, fails, initialized, instantiate


def test_fmu_state_reproduces_the_trajectory_bitwise(fmu):
    cs = initialized(fmu, start={"F": F_CONST})
    cs.setRealInputDerivatives([VR["F"]], [1], [F_RAMP[1]])
    co_simulate(cs, 0.0, 300)
    state = cs.getFMUstate()
    first = co_simulate(cs, 0.3, 300)  # passes the kinks near 0.5 s
    cs.setFMUstate(state)
    second = co_simulate(cs, 0.3, 300)
    assert first.tobytes() == second.tobytes()
    cs.freeFMUstate(state)
    cs.terminate()
    cs.freeInstance()


def test_serialized_state_continues_bitwise_in_a_new_instance(fmu):
    a = initialized(fmu, start={"F": F_CONST})
    co_simulate(a, 0.0, 300)
    state = a.getFMUstate()
    data = a.serializeFMUstate(state)
    expected = co_simulate(a, 0.3, 300)

    b = instantiate(fmu)  # not even initialized: the state carries everything
    restored = b.deSerializeFMUstate(data)
    assert b.serializeFMUstate(restored) == data
    b.setFMUstate(restored)
    assert co_simulate(b, 0.3, 300).tobytes() == expected.tobytes()
    for instance, s in ((a, state), (b, restored)):
        instance.freeFMUstate(s)
        instance.terminate()
        instance.freeInstance()


# The header of a serialized state: magic (4 bytes), interface type (4), size (8), hash of
# the instantiation token (8, from byte 16), FNV-1a 64 checksum of the body (8, from byte 24);
# the body (the instance's snapshot) from byte 32 starts with the time (8) and the Reals (8 each).
BODY = 32


def real_at(name):
    return BODY + 8 + 8 * VR[name]


def fnv1a(data):
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) % 2**64
    return h


def forged(data, name, value):
    """The data with a Real overwritten and the checksum made to match."""
    at = real_at(name)
    body = data[BODY:at] + np.float64(value).tobytes() + data[at + 8:]
    return data[:24] + fnv1a(body).to_bytes(8, sys.byteorder) + body


@pytest.mark.parametrize("corrupt, message", [
    (lambda d: d[:-1], "the data has"),
    (lambda d: b"X" + d[1:], "the data is not an FMU state of this runtime"),
    (lambda d: d[:16] + bytes([d[16] ^ 1]) + d[17:], "belongs to another model"),
    (lambda d: d[:BODY + 40] + bytes(range(1, 41)) + d[BODY + 80:], "is corrupted (checksum mismatch)"),
    (lambda d: d[:-1] + bytes([d[-1] ^ 0x80]), "is corrupted (checksum mismatch)"),
    (lambda d: forged(d, "x1", np.nan), 'invalid FMU state: variable "x1" = nan is not finite'),
    (lambda d: forged(d, "m1", 0.0),
     'invalid FMU state: variable "m1" = 0 is outside the allowed range [0.001, inf]'),
    (lambda d: forged(d, "m2", 20.0), 'invalid FMU state: parameter "m2" = 20 must not exceed "m1" = 10'),
], ids=["size", "magic", "token", "body", "last byte", "NaN state", "parameter range", "parameters"])
def test_corrupt_serialized_state_is_refused(fmu, corrupt, message):
    cs = initialized(fmu)
    data = cs.serializeFMUstate(cs.getFMUstate())
    assert np.frombuffer(data, offset=real_at("x1"), count=1)[0] == H0  # the layout above
    fails(cs.deSerializeFMUstate, corrupt(data))
    [error] = cs.log.errors()
    assert error.startswith("fmi2DeSerializeFMUstate: ") and message in error


def test_state_of_the_other_interface_type_is_refused(fmu):
    cs = initialized(fmu)
    data = cs.serializeFMUstate(cs.getFMUstate())
    me = initialized(fmu, "me")
    fails(me.deSerializeFMUstate, data)
    assert me.log.errors() == [
        "fmi2DeSerializeFMUstate: the FMU state belongs to a Co-Simulation instance"]
