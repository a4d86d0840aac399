"""meshcat's server, bound where it is told: ``python -m viz.meshcat_server [--host H] [--port P]``.

meshcat 0.3.2's own server binds its web port to every interface, whatever URL it prints, so
anyone on the network could read the results. This one binds the web server to ``--host``
(default 127.0.0.1, this machine only) and the zmq command port to 127.0.0.1 always (it drives
the scene). It prints ``zmq_url=`` and ``web_url=`` lines, as meshcat's does, and serves until
terminated.

It answers only requests addressed to a name it serves (``allowed_host``): a page elsewhere that
points a DNS name at this machine (DNS rebinding) gets 403, page and websocket alike.
"""

from __future__ import annotations

import argparse


LOOPBACK = ("localhost", "127.0.0.1", "::1")
WILDCARDS = ("0.0.0.0", "::", "")


def allowed_host(host_header_name, bound):
    """Whether a request's Host name (port and IPv6 brackets off) is one this server serves:
    loopback and the bound address; on a wildcard bind, also any IP literal and this machine's
    own name, never another DNS name."""
    import ipaddress
    import socket

    name = host_header_name.strip("[]").lower()
    if name in LOOPBACK or name == bound.lower():
        return True
    if bound in WILDCARDS:
        try:
            ipaddress.ip_address(name)
            return True
        except ValueError:
            return name in (socket.gethostname().lower(), socket.getfqdn().lower())
    return False


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--overlay", default=None, help="an HTML file inserted into the viewer's page (legend, readout)")
    args = p.parse_args(argv)

    import os

    import tornado.routing
    import tornado.web
    from meshcat.servers import zmqserver
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    page = None
    if args.overlay:
        with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as f:
            index = f.read()
        with open(args.overlay, encoding="utf-8") as f:
            extra = f.read()
        i = index.rfind("</body>")
        page = index[:i] + extra + index[i:]

    class Page(tornado.web.RequestHandler):
        def get(self, *_):
            self.set_header("Cache-Control", "no-store")
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(page)

    class Bridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            if page is not None:        # the viewer's page with the overlay, before the static files
                app.wildcard_router.rules.insert(0, tornado.routing.Rule(
                    tornado.routing.PathMatches(r"/static/(index\.html)?$"), Page))
            find = app.find_handler

            def guarded(request, **kw):
                if not allowed_host(request.host_name, args.host):
                    return app.get_handler_delegate(request, tornado.web.ErrorHandler, {"status_code": 403})
                return find(request, **kw)

            app.find_handler = guarded
            return app

    listen = tornado.web.Application.listen

    def bound_listen(self, port, address=None, **kw):
        return listen(self, port, address=args.host, **kw)

    tornado.web.Application.listen = bound_listen      # the bridge passes no address
    bridge = Bridge(host="127.0.0.1", port=args.port)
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
