"""Helpers of the Python server tests (python_client_test.py, hostile_client_test.py): stubs generated from the
.proto files with grpc_tools at test time, the discern-server binary as a child process, and pass/fail checks.

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import server_test_util as util
    util.generate_stubs(PROTO_DIR, TEST_PROTO_DIR, WORK)  # then: from discern.v1 import discern_service_pb2
    proc, addresses = util.start_server(SERVER, ["--port=0", "--model_store=:memory:"])
    util.check(ok, "what was checked")
    util.check(util.stop_server(proc) == 0, "SIGTERM -> exit status 0")
    util.finish()  # exit status 1 if a check failed

PROTO_DIR holds discern/v1/*.proto, TEST_PROTO_DIR grpc/health/v1/health.proto (tests/server/protos).
"""

import os
import re
import signal
import subprocess
import sys

failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        failures.append(what)


def finish():
    if failures:
        print("%d check(s) failed" % len(failures))
        sys.exit(1)
    print("all checks passed")


def generate_stubs(proto_dir, test_proto_dir, work):
    """Writes the discern.v1 and health stubs under WORK/stubs, adds that folder to sys.path and returns it."""
    from grpc_tools import protoc

    import grpc_tools

    stubs = os.path.join(work, "stubs")
    os.makedirs(stubs, exist_ok=True)
    well_known = os.path.join(os.path.dirname(grpc_tools.__file__), "_proto")
    # The health proto goes to a module path of its own (a generated "grpc" package would shadow grpcio); its
    # package, and so the wire name grpc.health.v1.Health, is unchanged.
    health_dir = os.path.join(work, "health_proto")
    os.makedirs(os.path.join(health_dir, "discern_test_health"), exist_ok=True)
    with open(os.path.join(test_proto_dir, "grpc/health/v1/health.proto")) as src, \
            open(os.path.join(health_dir, "discern_test_health/health.proto"), "w") as dst:
        dst.write(src.read())
    protos = [os.path.join("discern/v1", f) for f in ("frame.proto", "scene.proto", "discern_service.proto")]
    args = ["protoc", "-I" + proto_dir, "-I" + health_dir, "-I" + well_known, "--python_out=" + stubs,
            "--grpc_python_out=" + stubs] + protos + ["discern_test_health/health.proto"]
    if protoc.main(args) != 0:
        sys.exit("grpc_tools.protoc failed")
    sys.path.insert(0, stubs)
    return stubs


def start_server(binary, args, stderr=None):
    """Starts discern-server with ARGS; returns the process and {"listening": HOST:PORT, "metrics": HOST:PORT}
    from the lines it prints (metrics only with --metrics_port). Kills it and exits when it prints neither."""
    proc = subprocess.Popen([binary] + args, stdout=subprocess.PIPE, stderr=stderr, text=True)
    want_metrics = any(a.startswith("--metrics_port") for a in args)
    addresses = {}
    for line in proc.stdout:
        m = re.match(r"^discern-server (listening|metrics) on (127\.0\.0\.1:\d+)$", line.strip())
        if m:
            addresses[m.group(1)] = m.group(2)
        if "listening" in addresses and ("metrics" in addresses or not want_metrics):
            break
    check("listening" in addresses, "server prints 'discern-server listening on HOST:PORT'")
    if want_metrics:
        check("metrics" in addresses, "server prints 'discern-server metrics on HOST:PORT'")
    if "listening" not in addresses or (want_metrics and "metrics" not in addresses):
        proc.kill()
        sys.exit(1)
    return proc, addresses


def stop_server(proc, timeout=30):
    """SIGTERM, then the exit status (None if it had to be killed after TIMEOUT seconds)."""
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return None
