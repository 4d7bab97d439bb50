"""Generic message decoders, chosen once per connection and cached.

ROS messages go through rosbags' typestores: a ROS 2 (Humble) or ROS 1 (Noetic) store with the
skeleton types registered, plus whatever types a source's own definitions bring (custom types
in a bag, the schema records of an MCAP). JSON messages are parsed with ``json``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ingest.msgs.definitions import register_ros1, register_ros2
from ingest.reader import Connection

Decoder = Callable[[bytes], Any]


class NoDefinitionError(Exception):
    """A connection whose type neither the typestore nor the source defines."""


class Decoders:
    """Decoders for the connections of one source."""

    def __init__(self) -> None:
        self._stores: dict[str, Typestore] = {}
        self._cache: dict[int, Decoder] = {}

    def _store(self, encoding: str) -> Typestore:
        if encoding not in self._stores:
            if encoding == "ros1":
                self._stores[encoding] = register_ros1(get_typestore(Stores.ROS1_NOETIC))
            else:
                self._stores[encoding] = register_ros2(get_typestore(Stores.ROS2_HUMBLE))
        return self._stores[encoding]

    def _learn(self, store: Typestore, connection: Connection) -> None:
        """Register the types of a connection's own definition that the store lacks."""
        text = connection.definition
        if not text.strip():
            return
        try:
            if text.lstrip().startswith(("module ", "//", "#include")) or "\nmodule " in text:
                types = get_types_from_idl(text)
            else:
                types = get_types_from_msg(text, connection.msgtype)
        except Exception:  # an unparsable definition leaves the store as it is
            return
        new = {name: fields for name, fields in types.items() if name not in store.fielddefs}
        if new:
            store.register(new)

    def for_connection(self, connection: Connection) -> Decoder:
        """The decoder of ``connection``; raises :class:`NoDefinitionError` if there is none."""
        if connection.id in self._cache:
            return self._cache[connection.id]
        if connection.encoding == "json":
            decoder: Decoder = json.loads
        elif connection.encoding in ("cdr", "ros1"):
            store = self._store(connection.encoding)
            if connection.msgtype not in store.fielddefs:
                self._learn(store, connection)
            if connection.msgtype not in store.fielddefs:
                raise NoDefinitionError(
                    f"no definition of {connection.msgtype!r} in the source or the typestore")
            msgtype = connection.msgtype
            if connection.encoding == "ros1":
                def decoder(data: bytes) -> Any:
                    return store.deserialize_ros1(data, msgtype)
            else:
                def decoder(data: bytes) -> Any:
                    return store.deserialize_cdr(data, msgtype)
        else:
            raise NoDefinitionError(f"message encoding {connection.encoding!r} is not supported")
        self._cache[connection.id] = decoder
        return decoder
