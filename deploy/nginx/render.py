#!/usr/bin/env python3
"""Writes deploy/nginx/affordd-fleet.conf with a fleet's addresses filled in.

    deploy/nginx/render.py --listen 0.0.0.0:50050 --writer 10.0.0.10:50051 \
        --replica 10.0.0.11:50051 --replica 10.0.0.12:50051 > /etc/nginx/affordd-fleet.conf

With --prefix DIR the config runs unprivileged in DIR (its pid file, error log and temporary
files there, in the foreground): nginx -c CONF -p DIR. The tests and benchmarks use that.
"""

import argparse
import os
import re
import sys

TEMPLATE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "affordd-fleet.conf")


def render(listen: str, writer: str, replicas, prefix: str = "") -> str:
    with open(TEMPLATE) as f:
        text = f.read()
    # One upstream line per replica, in place of the template's two.
    lines = re.findall(r"^ *server \S+ max_fails.*# replica \d+\n", text, re.M)
    if len(lines) < 1:
        raise ValueError("the template has no replica lines")
    replica_lines = "".join(
        re.sub(r"server \S+", f"server {address}", lines[0]).replace("# replica 1",
                                                                     f"# replica {i}")
        for i, address in enumerate(replicas, start=1))
    text = text.replace("".join(lines), replica_lines)
    text, n = re.subn(r"server \S+;  # writer", f"server {writer};  # writer", text)
    if n != 1:
        raise ValueError("the template has no writer line")
    text, n = re.subn(r"listen \S+ http2;", f"listen {listen} http2;", text)
    if n != 1:
        raise ValueError("the template has no listen line")
    if prefix:
        text = text.replace("worker_processes auto;", f"worker_processes 1;\ndaemon off;\n"
                            f"pid {prefix}/nginx.pid;\nerror_log {prefix}/error.log warn;")
        temp = "\n".join(f"  {kind}_temp_path {prefix}/{kind};" for kind in
                         ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
        text = text.replace("http {", "http {\n  access_log off;\n" + temp, 1)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--listen", required=True)
    parser.add_argument("--writer", required=True)
    parser.add_argument("--replica", action="append", required=True)
    parser.add_argument("--prefix", default="")
    args = parser.parse_args()
    sys.stdout.write(render(args.listen, args.writer, args.replica, args.prefix))
    return 0


if __name__ == "__main__":
    sys.exit(main())
