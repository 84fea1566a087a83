"""``twolink web``: serve the browser lab from the installed package on 127.0.0.1 and open it.

Browsers refuse ES modules from ``file://`` pages, so the page needs a web server, even on one's own
machine; this is the smallest one: the package's ``web`` folder, on the loopback interface only,
until Ctrl-C.
"""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add ``web``."""
    p = subparsers.add_parser(
        "web",
        description="Serve the lab's browser version (the follow, wall, spring and workspace scenes, simulated "
                    "in the page) on http://127.0.0.1 and open it in the default browser. Nothing is sent "
                    "anywhere: the server listens on the loopback interface only. Ctrl-C stops it.")
    p.add_argument("--port", type=int, default=0, metavar="N",
                   help="port to listen on, 1-65535 (default: any free port)")
    p.add_argument("--no-browser", action="store_true", help="only serve and print the address; open nothing")
    p.set_defaults(handler=run_web)


def web_root():
    """The folder of the page's files in the installed package."""
    from importlib.resources import files

    return files("twolink") / "web"


def make_server(port: int = 0):
    """A threading HTTP server for the page on 127.0.0.1:``port`` (0: any free port); not started."""
    import functools
    import http.server
    from pathlib import Path

    if not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"--port must be an integer in 1..65535 (or 0 for any free port), got {port!r}")
    root = Path(str(web_root()))
    if not (root / "index.html").is_file():
        raise OSError(f"the browser lab's files are missing from the installed package (no {root / 'index.html'}); "
                      "reinstall twolink")

    class Handler(http.server.SimpleHTTPRequestHandler):
        # ES modules load only with a JavaScript type; some systems' mimetypes map .js otherwise.
        extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                          ".js": "text/javascript", ".mjs": "text/javascript", ".json": "application/json",
                          ".css": "text/css", ".html": "text/html"}

        def log_message(self, *args):
            pass

    return http.server.ThreadingHTTPServer(("127.0.0.1", port), functools.partial(Handler, directory=str(root)))


def open_browser(url: str) -> bool:
    """Open ``url`` in the default browser; False when none could be opened."""
    import webbrowser

    return webbrowser.open(url)


def serve(httpd) -> None:
    """Serve until Ctrl-C, then close the socket."""
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        httpd.server_close()


def run_web(args) -> int:
    httpd = make_server(args.port)
    url = f"http://127.0.0.1:{httpd.server_address[1]}/"
    print(f"twolink lab in the browser at {url} (Ctrl-C stops the server)", flush=True)
    if not args.no_browser and not open_browser(url):
        print(f"no browser could be opened here: open {url} yourself", file=sys.stderr, flush=True)
    serve(httpd)
    return 0
