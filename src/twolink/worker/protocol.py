"""The worker's wire format: what twolink and the child process say to each other.

Every message is a :data:`HEADER` (a code and the payload's length) and the payload.
twolink sends requests (pickles are allowed one way only, into the child: nothing
the child sends is ever unpickled); the child answers with packed floats, UTF-8
text or JSON. The hot path, a torque call, is :data:`TORQUE_IN` out and
:data:`TORQUE_OUT` back: 96 and 24 bytes.
"""

from __future__ import annotations

import struct

HEADER = struct.Struct("<BI")          # code, payload length in bytes
MAX_PAYLOAD = 1 << 20                   # a longer reply is a broken child

# requests (twolink -> child)
TORQUE, RESET, ARM, PARAMS, CALL, QUIT = 1, 2, 3, 4, 5, 6
# replies (child -> twolink)
OK, ERROR, TODO, INFO, STARTED = 0, 1, 2, 3, 4

# t, q (2), qd (2), f_contact (2), dt, target (2), force (2), CPU-time limit (s): one torque (or reset) call
TORQUE_IN = struct.Struct("<13d")
# the torque (2) and the seconds the user's call took, measured in the child
TORQUE_OUT = struct.Struct("<3d")
ELAPSED = struct.Struct("<d")
# a checked function's reply: the length in bytes of its answer's floats, the floats, then JSON (the
# twolink functions it called, see twolink.worker.record)
CALL_OUT = struct.Struct("<I")


def frame(code: int, payload: bytes = b"") -> bytes:
    """One message: header and payload."""
    return HEADER.pack(code, len(payload)) + payload
