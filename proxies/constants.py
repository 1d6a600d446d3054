"""libplayerc++'s constants that controllers pass to the client (player.h, utility.h).

A ported Player controller typically starts with ``SetDataMode(PLAYER_DATAMODE_PULL)`` and
``SetReplaceRule(True, PLAYER_MSGTYPE_DATA)``; these are the values those calls take.
"""

from __future__ import annotations

#: Data modes (interfaces/001_player.def).
PLAYER_DATAMODE_PUSH = 1
PLAYER_DATAMODE_PULL = 2
#: Message types (player.h).
PLAYER_MSGTYPE_DATA = 1
PLAYER_MSGTYPE_CMD = 2
PLAYER_MSGTYPE_REQ = 3
PLAYER_MSGTYPE_RESP_ACK = 4
PLAYER_MSGTYPE_SYNCH = 5
PLAYER_MSGTYPE_RESP_NACK = 6
#: Player's own host and port (utility.h); zenstage's server listens on 7447 by default.
PLAYER_HOSTNAME = "localhost"
PLAYER_PORTNUM = 6665

__all__ = [
    "PLAYER_DATAMODE_PULL",
    "PLAYER_DATAMODE_PUSH",
    "PLAYER_HOSTNAME",
    "PLAYER_MSGTYPE_CMD",
    "PLAYER_MSGTYPE_DATA",
    "PLAYER_MSGTYPE_REQ",
    "PLAYER_MSGTYPE_RESP_ACK",
    "PLAYER_MSGTYPE_RESP_NACK",
    "PLAYER_MSGTYPE_SYNCH",
    "PLAYER_PORTNUM",
]
