"""The MCAP log's message encoding and its reader on damaged input."""

import json
import math

from hypothesis import given, settings
from strategies import messages
from twr.link.frame import Message
from twr.link.mcaplog import to_json


def _reject(constant):
    raise ValueError(f"{constant} is not JSON")


@settings(max_examples=2000, deadline=None)
@given(messages())
def test_logged_json_is_strict_json_and_matches_json_dumps(msg):
    name, fields, seq, t_us = msg
    device_us = t_us + 3 * 2**32  # unwrapped device time can exceed 32 bits
    text = to_json(Message(name, seq, t_us, fields), device_us)
    doc = json.loads(text, parse_constant=_reject)  # NaN/Infinity would be rejected
    finite = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
              for k, v in fields.items()}
    assert doc == {"seq": seq, "t_us": device_us, **finite}
    if finite == fields:
        assert text == json.dumps({"seq": seq, "t_us": device_us, **fields},
                                  separators=(",", ":")).encode()
