"""What a ROS 2 node on rmw_zenoh does on the wire, written from rmw_zenoh's sources and with
independent libraries only: `rosbags` (CDR and RIHS01 type hashes), `eclipse-zenoh` (the session
and zenoh-ext's serializer), `xxhash` (the GID). Nothing here imports or calls swarmcast code.

References (ros2/rmw_zenoh):
- key expressions: `<domain>/<topic>/<dds type>/<type hash>` (docs/design.md, "Topic and Service
  name mapping to Zenoh key expressions");
- liveliness tokens: `@ros2_lv/<domain>/<zid>/<nid>/<id>/<entity>/<enclave>/<namespace>/<node>
  [/<topic>/<type>/<hash>/<qos>]`, `/` written as `%` (rmw_zenoh_cpp/src/detail/liveliness_utils.cpp,
  `Entity::Entity`);
- the GID: XXH3-128 of the token, low 64 bits then high 64 bits (same file);
- the attachment: zenoh-ext serialization of (int64 sequence number, int64 source timestamp,
  std::array<uint8_t, 16> GID) (rmw_zenoh_cpp/src/detail/attachment_helpers.cpp).
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path

import xxhash
import zenoh
import zenoh.ext as zext
from rosbags.typesys import Stores, get_typestore

REPO = Path(__file__).resolve().parents[2]
SESSION_CONFIG = REPO / "examples" / "zenoh" / "ros2-session.json5"
ROUTER_CONFIG = REPO / "examples" / "zenoh" / "ros2-router.json5"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# ROS 2's default QoS (reliable, volatile, keep-last 10) as rmw_zenoh writes it in a token.
DEFAULT_QOS = "::,10:,:,:,,"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def router(port: int, connect: list[int] | None = None) -> zenoh.Session:
    """A zenoh router with rmw_zenohd's settings, on 127.0.0.1:port."""
    config = zenoh.Config.from_file(str(ROUTER_CONFIG))
    config.insert_json5("listen/endpoints", f'["tcp/127.0.0.1:{port}"]')
    if connect:
        endpoints = ", ".join(f'"tcp/127.0.0.1:{p}"' for p in connect)
        config.insert_json5("connect/endpoints", f"[{endpoints}]")
    return zenoh.open(config)


def session(router_port: int, mode: str = "peer") -> zenoh.Session:
    """A ROS 2 node's session with rmw_zenoh's default settings, connected to a router."""
    config = zenoh.Config.from_file(str(SESSION_CONFIG))
    config.insert_json5("mode", f'"{mode}"')
    config.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{router_port}"]')
    if mode == "client":
        config.insert_json5("listen/endpoints", "[]")
    return zenoh.open(config)


def ros_type(dds_name: str) -> str:
    """`geometry_msgs::msg::dds_::Twist_` → `geometry_msgs/msg/Twist`."""
    package, kind, _, name = dds_name.split("::")
    assert name.endswith("_"), dds_name
    return f"{package}/{kind}/{name[:-1]}"


def dds_name(type_name: str) -> str:
    package, kind, name = type_name.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def key(domain: int, topic: str, type_name: str) -> str:
    return f"{domain}/{topic.strip('/')}/{dds_name(type_name)}/{TYPESTORE.hash_rihs01(type_name)}"


@dataclass
class Attachment:
    sequence_number: int
    source_timestamp_ns: int
    gid: bytes


def parse_attachment(raw: bytes) -> Attachment:
    """As rmw_zenoh's `AttachmentData(const zenoh::Bytes &)`: int64, int64, a 16-byte array."""
    seq, stamp, gid = zext.z_deserialize(
        tuple[zext.Int64, zext.Int64, list[zext.UInt8]], zenoh.ZBytes(raw)
    )
    assert len(gid) == 16, gid
    return Attachment(seq, stamp, bytes(gid))


def make_attachment(seq: int, gid: bytes) -> zenoh.ZBytes:
    return zext.z_serialize(
        (zext.Int64(seq), zext.Int64(time.time_ns()), [zext.UInt8(b) for b in gid])
    )


def gid(token: str) -> bytes:
    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(16, "little")


@dataclass
class Token:
    """One liveliness token, split as rmw_zenoh's `Entity::make(const std::string &)` does."""

    text: str
    domain: int
    zid: str
    node_id: str
    entity_id: str
    kind: str
    namespace: str
    node: str
    topic: str | None = None
    type_name: str | None = None
    type_hash: str | None = None
    qos: str | None = None

    @staticmethod
    def parse(text: str) -> "Token":
        parts = text.split("/")
        assert parts[0] == "@ros2_lv" and len(parts) >= 9, text
        assert all(parts), f"an empty part: {text}"
        unmangle = lambda s: s.replace("%", "/")  # noqa: E731
        token = Token(
            text, int(parts[1]), parts[2], parts[3], parts[4], parts[5],
            unmangle(parts[7]), unmangle(parts[8]),
        )
        if token.kind != "NN":
            assert len(parts) == 13, text
            token.topic = unmangle(parts[9])
            token.type_name = ros_type(unmangle(parts[10]))
            token.type_hash = parts[11]
            token.qos = parts[12]
        return token


def graph(s: zenoh.Session, domain: int = 0) -> list[Token]:
    replies = s.liveliness().get(f"@ros2_lv/{domain}/**", timeout=3.0)
    return [Token.parse(str(r.ok.key_expr)) for r in replies if r.ok is not None]


class Node:
    """A minimal ROS 2 node as rmw_zenoh declares it: a node token, publishers with their tokens,
    GIDs and attachments, CDR payloads from rosbags."""

    def __init__(self, s: zenoh.Session, name: str, domain: int = 0):
        self.s, self.name, self.domain = s, name, domain
        self.zid = str(s.zid())
        self.next_id = 1
        self.tokens = [s.liveliness().declare_token(self._token("0", "NN"))]

    def _token(self, entity_id: str, kind: str, topic: str | None = None,
               type_name: str | None = None) -> str:
        text = f"@ros2_lv/{self.domain}/{self.zid}/0/{entity_id}/{kind}/%/%/{self.name}"
        if topic is not None:
            text += (f"/{topic.replace('/', '%')}/{dds_name(type_name)}/"
                     f"{TYPESTORE.hash_rihs01(type_name)}/{DEFAULT_QOS}")
        return text

    def publisher(self, topic: str, type_name: str) -> "Publisher":
        token = self._token(str(self.next_id), "MP", topic, type_name)
        self.next_id += 1
        self.tokens.append(self.s.liveliness().declare_token(token))
        return Publisher(self.s.declare_publisher(key(self.domain, topic, type_name)),
                         type_name, gid(token))


class Publisher:
    def __init__(self, inner, type_name: str, gid_bytes: bytes):
        self.inner, self.type_name, self.gid, self.seq = inner, type_name, gid_bytes, 0

    def put(self, message) -> None:
        self.seq += 1
        payload = TYPESTORE.serialize_cdr(message, self.type_name)
        self.inner.put(bytes(payload), attachment=make_attachment(self.seq, self.gid))


def msg(type_name: str):
    return TYPESTORE.types[type_name]


def stamp(t_s: float):
    ns = round(t_s * 1e9)
    return msg("builtin_interfaces/msg/Time")(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def pose_stamped(t_s: float, xyz, frame: str = "world"):
    m = msg
    return m("geometry_msgs/msg/PoseStamped")(
        header=m("std_msgs/msg/Header")(stamp=stamp(t_s), frame_id=frame),
        pose=m("geometry_msgs/msg/Pose")(
            position=m("geometry_msgs/msg/Point")(x=xyz[0], y=xyz[1], z=xyz[2]),
            orientation=m("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )


def twist(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    v = msg("geometry_msgs/msg/Vector3")
    return msg("geometry_msgs/msg/Twist")(linear=v(x=x, y=y, z=z), angular=v(x=0.0, y=0.0, z=0.0))


def swarmcast_bin() -> str:
    return os.environ.get("SWARMCAST_BIN", str(REPO / "target" / "release" / "swarmcast"))
