"""twr.link — the telemetry protocol, transports and live logging.

Public API::

    link.CATALOG                      # name -> MessageDef (id, direction, fields, units)
    link.encode(name, fields, seq=0, t_us=0, dialect="binary") -> bytes
    link.Decoder(dialect="auto")      # .feed(bytes) -> list[Message]; .stats -> dict
    link.decode_batch(buffer)         # whole binary capture -> numpy columns per message
"""

from .batch import decode_batch
from .catalog import BY_ID, CATALOG, PROTOCOL_VERSION, Field, MessageDef
from .decoder import Decoder
from .frame import Message, encode

__all__ = ["BY_ID", "CATALOG", "PROTOCOL_VERSION", "Decoder", "Field", "Message", "MessageDef",
           "decode_batch", "encode"]
