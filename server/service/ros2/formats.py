"""rmw_zenoh's wire formats (ROS 2 Jazzy and later): what a ROS 2 node on Zenoh reads and writes.

This module is the ROS 2 side's one contract, as ``proxies/wire.py`` is the native one: the
key of a topic's data, the liveliness tokens by which nodes find each other, the QoS string in
those tokens, the attachment on every sample and the CDR header. It imports nothing but the
standard library and ``xxhash`` (the entity GID), so the recorder and the tests use it too.

Formats (rmw_zenoh_cpp's ``liveliness_utils.cpp``, ``attachment_helpers.cpp``, ``qos.cpp``):

- data: ``<domain>/<topic without its leading slash>/<DDS type name>/<type hash>``;
- a node's token ``@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<namespace>/<node>``, a
  publisher's (``MP``) or subscription's (``MS``) the same with its own entity id and
  ``/<topic>/<type>/<hash>/<qos>`` after the node; ``/`` inside a name is written ``%`` (so the
  root namespace and the default enclave, both ``/``, are ``%``);
- QoS: ``<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:
  <liveliness>,<lease s>,<ns>``, each field empty where it is rmw_zenoh's default (reliable,
  volatile, keep last 42, infinite, automatic);
- attachment (zenoh-ext serialization): ``sequence_number`` (i64 LE), ``source_timestamp``
  (i64 LE, ns since the epoch), ``source_gid`` (a 16-element sequence: its length as a LEB128
  varint, 0x10, then the 16 bytes);
- payload: CDR after the 4-byte encapsulation header ``00 01 00 00`` (little endian).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

ADMIN_SPACE = "@ros2_lv"
NODE, PUBLISHER, SUBSCRIPTION = "NN", "MP", "MS"
#: rmw_zenoh writes "/" inside a name as this (a Zenoh key cannot hold an empty chunk)
SLASH = "%"
#: the encapsulation header of little-endian plain CDR, first 4 bytes of every payload
CDR_LE = b"\x00\x01\x00\x00"
#: ROS 2's domains (REP 2000's DDS port mapping leaves 0-232 usable)
MAX_DOMAIN_ID = 232
#: rmw_zenoh's default history depth, written as an empty field in a QoS string
DEFAULT_DEPTH = 42
#: the type hash a distro without type hashes (Humble) puts in its keys
NO_TYPE_HASH = "TypeHashNotSupported"
GID_BYTES = 16
_ATTACHMENT = struct.Struct("<qqB")


class FormatError(ValueError):
    """A key, token or attachment that is not in rmw_zenoh's format (one line)."""


@dataclass(frozen=True)
class RosType:
    """A ROS 2 message type: ``pkg/msg/Name``, with its RIHS01 type hash."""

    name: str
    hash: str

    @property
    def dds(self) -> str:
        return dds_type_name(self.name)


def dds_type_name(ros_type: str) -> str:
    """``nav_msgs/msg/Odometry`` -> ``nav_msgs::msg::dds_::Odometry_`` (the name keys carry)."""
    parts = ros_type.split("/")
    if len(parts) != 3 or not all(parts):
        raise FormatError(f"{ros_type!r} is not a ROS 2 type name (pkg/msg/Name)")
    pkg, sub, name = parts
    return f"{pkg}::{sub}::dds_::{name}_"


def ros_type_name(dds: str) -> str:
    """The inverse of :func:`dds_type_name`."""
    parts = dds.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_") or len(parts[3]) < 2:
        raise FormatError(f"{dds!r} is not a DDS type name (pkg::msg::dds_::Name_)")
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"


def mangle(name: str) -> str:
    """A ROS name as one chunk of a liveliness token: every ``/`` written ``%``."""
    return name.replace("/", SLASH)


def demangle(chunk: str) -> str:
    return chunk.replace(SLASH, "/")


def check_domain(domain: int) -> int:
    if isinstance(domain, bool) or not isinstance(domain, int) or not 0 <= domain <= MAX_DOMAIN_ID:
        raise FormatError(f"ROS 2 domain id {domain!r}: expected an integer 0-{MAX_DOMAIN_ID}")
    return domain


def check_topic(topic: str) -> str:
    """A fully qualified topic name (``/r0/odom``): what this server publishes under."""
    chunks = topic.split("/")
    if not topic.startswith("/") or len(chunks) < 2 or not all(chunks[1:]):
        raise FormatError(f"topic {topic!r}: expected an absolute ROS name like /r0/odom")
    if set(topic) & set("*$#?% "):
        raise FormatError(f"topic {topic!r}: no * $ # ? % or space in a ROS 2 name on Zenoh")
    return topic


def data_key(domain: int, topic: str, t: RosType) -> str:
    """Where a topic's samples go: ``0/r0/odom/nav_msgs::msg::dds_::Odometry_/RIHS01_...``."""
    return f"{check_domain(domain)}/{check_topic(topic).strip('/')}/{t.dds}/{t.hash}"


@dataclass(frozen=True)
class DataKey:
    domain: int
    topic: str  # fully qualified, with its leading slash
    type_name: str  # pkg/msg/Name
    type_hash: str


def parse_data_key(key: str) -> DataKey:
    """A data key's parts; raises FormatError for anything else (a token, a native key)."""
    chunks = key.split("/")
    if len(chunks) < 4 or not chunks[0].isdigit():
        raise FormatError(f"key {key!r}: expected <domain>/<topic>/<type>/<hash>")
    t = ros_type_name(chunks[-2])
    return DataKey(int(chunks[0]), "/" + "/".join(chunks[1:-2]), t, chunks[-1])


def qos_string(depth: int = 10, best_effort: bool = False) -> str:
    """A QoS chunk: reliable (or best effort), volatile, keep last ``depth``, the rest default."""
    reliability = "2" if best_effort else ""  # RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT == 2
    d = "" if depth == DEFAULT_DEPTH else str(depth)
    return f"{reliability}::,{d}:,:,:,,"


def _token(
    domain: int,
    zid: str,
    nid: int,
    eid: int,
    kind: str,
    node: str,
    namespace: str,
    enclave: str,
    *topic: str,
) -> str:
    head = [ADMIN_SPACE, str(check_domain(domain)), zid, str(nid), str(eid), kind]
    return "/".join([*head, mangle(enclave), mangle(namespace), mangle(node), *topic])


def node_token(
    domain: int, zid: str, nid: int, node: str, namespace: str = "/", enclave: str = "/"
) -> str:
    """A node's liveliness token (its entity id is its node id)."""
    return _token(domain, zid, nid, nid, NODE, node, namespace, enclave)


def entity_token(
    domain: int,
    zid: str,
    nid: int,
    eid: int,
    kind: str,
    node: str,
    topic: str,
    t: RosType,
    qos: str,
    namespace: str = "/",
    enclave: str = "/",
) -> str:
    """A publisher's (``MP``) or subscription's (``MS``) liveliness token."""
    if kind not in (PUBLISHER, SUBSCRIPTION):
        raise FormatError(f"entity kind {kind!r}: expected {PUBLISHER} or {SUBSCRIPTION}")
    topic_chunks = (mangle(check_topic(topic)), t.dds, t.hash, qos)
    return _token(domain, zid, nid, eid, kind, node, namespace, enclave, *topic_chunks)


@dataclass(frozen=True)
class Token:
    domain: int
    zid: str
    nid: str
    eid: str
    kind: str
    enclave: str
    namespace: str
    node: str
    topic: str | None = None
    type_name: str | None = None  # the DDS name, as the token spells it
    type_hash: str | None = None
    qos: str | None = None


def parse_token(key: str) -> Token:
    """A liveliness token's parts (the nodes of other processes, for tools and tests)."""
    c = key.split("/")
    if len(c) < 9 or c[0] != ADMIN_SPACE or not c[1].isdigit() or not all(c):
        raise FormatError(f"token {key!r}: expected {ADMIN_SPACE}/<domain>/<zid>/<nid>/<id>/...")
    kind = c[5]
    if kind == NODE:
        return Token(
            int(c[1]), c[2], c[3], c[4], kind, demangle(c[6]), demangle(c[7]), demangle(c[8])
        )
    if len(c) != 13:
        raise FormatError(f"token {key!r}: a {kind} token has 13 chunks, this one {len(c)}")
    return Token(
        int(c[1]),
        c[2],
        c[3],
        c[4],
        kind,
        demangle(c[6]),
        demangle(c[7]),
        demangle(c[8]),
        demangle(c[9]),
        c[10],
        c[11],
        c[12],
    )


def gid(token: str) -> bytes:
    """An entity's 16-byte GID as rmw_zenoh derives it: XXH3-128 of its liveliness token, low
    64 bits then high 64 bits, each little endian."""
    import xxhash

    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def attachment(sequence_number: int, source_timestamp_ns: int, source_gid: bytes) -> bytes:
    """A sample's attachment (rmw_zenoh >= 0.2.4 on Jazzy: values only, no names)."""
    if len(source_gid) != GID_BYTES:
        raise FormatError(f"source_gid: expected {GID_BYTES} bytes, got {len(source_gid)}")
    return _ATTACHMENT.pack(sequence_number, source_timestamp_ns, GID_BYTES) + source_gid


@dataclass(frozen=True)
class Attachment:
    sequence_number: int
    source_timestamp: int
    source_gid: bytes


def parse_attachment(raw: bytes) -> Attachment:
    if len(raw) != _ATTACHMENT.size + GID_BYTES:
        raise FormatError(
            f"attachment: expected {_ATTACHMENT.size + GID_BYTES} bytes, got {len(raw)}"
        )
    seq, ts, n = _ATTACHMENT.unpack_from(raw)
    if n != GID_BYTES:
        raise FormatError(f"attachment: source_gid of {n} bytes, expected {GID_BYTES}")
    return Attachment(seq, ts, bytes(raw[_ATTACHMENT.size :]))
