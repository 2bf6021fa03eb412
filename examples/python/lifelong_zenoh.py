"""The Zenoh session settings both examples use: peers that meet only the endpoints given.

lifelong's services keep to loopback endpoints they are told, with multicast scouting and
gossip off, so that a session opens no UDP socket and finds no one by chance; a Python plant
or subscriber beside them does the same.
"""

import json


def add_session_arguments(parser):
    """The flags `zenoh_config` reads, and the plant id both scripts key their topics by."""
    parser.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                        help="Zenoh endpoint to connect to (repeatable), e.g. tcp/127.0.0.1:7448")
    parser.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                        help="Zenoh endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--mode", choices=["peer", "client"], default="peer",
                        help="Zenoh mode (default peer)")
    parser.add_argument("--plant", default="heater", metavar="ID",
                        help="plant id in the keys (default heater)")


def zenoh_config(zenoh, args, timestamps=False):
    """A Zenoh config from `args.mode`, `args.listen` and `args.connect`: no multicast
    scouting, no gossip, nothing listened on unless asked; `timestamps` on for a publisher
    whose samples the recorder logs with their Zenoh time. `zenoh` is the imported module, so
    that a script that runs offline never needs it."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(args.mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(args.listen))
    config.insert_json5("connect/endpoints", json.dumps(args.connect))
    if timestamps:
        config.insert_json5("timestamping/enabled", "true")
    return config
