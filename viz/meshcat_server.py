"""meshcat's server, bound where it is told: ``python -m viz.meshcat_server [--host H] [--port P]``.

meshcat 0.3.2's own server binds its web port to every interface whatever URL it prints
(``../shared/NOTES.md``), so anyone on the network could read the results. This one binds the
web server to ``--host`` (default 127.0.0.1, this machine only) and the zmq command port to
127.0.0.1 always (it drives the scene). It prints ``zmq_url=`` and ``web_url=`` lines, as
meshcat's does, and serves until terminated.
"""

from __future__ import annotations

import argparse


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=None)
    args = p.parse_args(argv)

    import tornado.web
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    listen = tornado.web.Application.listen

    def bound_listen(self, port, address=None, **kw):
        return listen(self, port, address=args.host, **kw)

    tornado.web.Application.listen = bound_listen      # the bridge passes no address
    bridge = ZMQWebSocketBridge(host="127.0.0.1", port=args.port)
    shown = args.host if args.host not in ("0.0.0.0", "::", "") else "127.0.0.1"
    if ":" in shown:
        shown = f"[{shown}]"
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
