#!/usr/bin/env python3
"""Hostile clients beside a well-behaved one, against the real discern-server binary (docs/hardening.md).

Starts discern-server (port 0, 2 workers, first-message timeout 5 s, at most 16 streams per peer). A
well-behaved client opens one LOSSLESS stream and sends one real frame at a time (TUM freiburg2 frame 1, PNG
colour + 16-bit depth PNG, structure discovery; a synthetic 160x120 frame without DISCERN_DATA_DIR), timing
each frame from its write to its result:
  - solo: 30 frames (after 3 not counted);
  - under attack: for ATTACK_S (60 s), while these run together in a hostile client process:
      * flood: one REAL_TIME stream of tiny frames (no image) with 512 KiB frame_ids, written as fast as the
        server takes them, its results read late (2 s pauses between 1 s of reading). Every result must be
        INVALID_ARGUMENT naming frame.frame_id and carry at most 256 bytes of the id, in frame order, and
        results + reported drops must equal the frames written; the stream ends OK.
      * quadratic cloud: Analyze of an unorganized cloud of QUAD_POINTS identical points (a 160x120 image,
        every pipeline), one call after the other with a 10 s deadline and 5 s pauses. Each must be answered
        OK (or RESOURCE_EXHAUSTED, a work budget refusing it) within the deadline: N equal points used to
        cost O(N^2).
      * bombs: every 0.25 s an Analyze whose colour is a 260 KB PNG of 16384 x 16384 pixels (with range data,
        so that the image header check decides: INVALID_ARGUMENT "PNG header says 16384x16384"), or a
        colour-only tabletop frame with a valid 4096 x 4096 PNG (FAILED_PRECONDITION naming frame.range:
        tabletop needs range data, refused before decoding).
      * idle streams: waves of 64 streams that open and never send. The per-peer limit leaves room for 14
        (16 less the two long streams above): the others get RESOURCE_EXHAUSTED naming max_streams_per_peer,
        the admitted ones DEADLINE_EXCEEDED naming stream_first_message_timeout_s after 5 s. The server's
        discern_active_streams (sampled every 0.5 s from its metrics endpoint) must never pass 16.
  - solo again: 30 frames, once the server has no analysis in flight (it must get there within 15 s).
The three parts are processes of their own (this script with --well-behaved / --hostile), so that they share
no interpreter lock, and the hostile one runs under SCHED_IDLE (on CPU time nothing else wants): on a small
machine the attackers' own Python work then does not take the CPU the measurement is about, while what the
server does for them runs at its normal priority.

Asserts: the well-behaved client's p99 under attack is at most 2x its solo p99 (the larger of the two solo
runs, so that load from outside the test that starts midway does not fail it; a frame not answered within 30 s
counts as 30 s and ends the run), every one of its frames is answered without error and its stream ends OK;
every hostile call got its code as above, and the server's discern_dropped_frames_total equals the drops the
flood was told about; afterwards the health service says SERVING and a normal Analyze is answered; the
server's peak resident memory (VmHWM) stays under RSS_BOUND_MB; SIGTERM ends it with exit status 0. Prints
every measured number.

Usage: hostile_client_test.py SERVER_BINARY PROTO_DIR TEST_PROTO_DIR WORK_DIR
"""

import json
import os
import queue
import struct
import subprocess
import sys
import threading
import time
import urllib.request
import zlib

ATTACK_S = 60.0
SOLO_FRAMES = 30
WARMUP_FRAMES = 3
P99_FACTOR = 2.0
# The server's VmHWM over the whole run, MiB: about 200 measured; a decoded bomb (805 MB as BGR) or a stream that
# kept its dropped frames' ids (300 MB per 300 of them) would pass it.
RSS_BOUND_MB = 768
QUAD_POINTS = 100000
QUAD_DEADLINE_S = 10.0
FLOOD_ID_BYTES = 512 << 10
IDLE_WAVE = 64
MAX_STREAMS_PER_PEER = 16
FIRST_MESSAGE_TIMEOUT_S = 5.0
FRAME_TIMEOUT_S = 30.0  # the well-behaved client gives up on a frame after this
IDLE_WAIT_S = 15.0  # the longest the server may stay busy with the attackers' calls after the attack


def import_stubs(stubs):
    sys.path.insert(0, stubs)
    global grpc, pb, pb_grpc, frame_pb2, scene_pb2
    import grpc  # noqa: F401
    from discern.v1 import discern_service_pb2 as pb
    from discern.v1 import discern_service_pb2_grpc as pb_grpc
    from discern.v1 import frame_pb2
    from discern.v1 import scene_pb2


def channel_to(address):
    return grpc.insecure_channel(address, options=[("grpc.max_receive_message_length", 64 << 20),
                                                   ("grpc.max_send_message_length", 64 << 20)])


def p99(values):
    s = sorted(values)
    return s[min(len(s) - 1, int(0.99 * len(s)))] if s else float("nan")


def p50(values):
    s = sorted(values)
    return s[len(s) // 2] if s else float("nan")


def report(tag, value):
    print(tag + " " + json.dumps(value), flush=True)


def good_frame():
    """A real TUM frame as a robot sends it (PNG + depth PNG), or a synthetic one without the data."""
    data = os.environ.get("DISCERN_DATA_DIR", "")
    color_path, depth_path = os.path.join(data, "tum/1.png"), os.path.join(data, "tum/1_depth.png")
    if data and os.path.exists(color_path) and os.path.exists(depth_path):
        with open(color_path, "rb") as f:
            color = f.read()
        with open(depth_path, "rb") as f:
            depth = f.read()
        intr = frame_pb2.CameraIntrinsics(width=640, height=480, fx=520.9, fy=521.0, cx=325.1, cy=249.7)
        return "TUM freiburg2 frame 1 (640x480 PNG + depth PNG)", frame_pb2.Frame(
            color=frame_pb2.ColorImage(encoded=frame_pb2.EncodedImage(encoding=frame_pb2.IMAGE_ENCODING_PNG,
                                                                      data=color)),
            color_intrinsics=intr, range_intrinsics=intr,
            range=frame_pb2.RangeData(depth_png=frame_pb2.EncodedDepth(png=depth, units_per_metre=5000.0)))
    # A red box on a grey table seen from above (160x120, raw RGB8 + UINT16 depth in millimetres).
    w, h, f = 160, 120, 131.25
    rgb, depth = bytearray(w * h * 3), bytearray(w * h * 2)
    for v in range(h):
        for u in range(w):
            inside = 60 <= u <= 100 and 40 <= v <= 80
            z = 0.8 if inside else 0.9 + 0.004 * v
            struct.pack_into("<H", depth, 2 * (v * w + u), int(z * 1000))
            rgb[3 * (v * w + u):3 * (v * w + u) + 3] = bytes((200, 40, 40) if inside else (120, 120, 120))
    intr = frame_pb2.CameraIntrinsics(width=w, height=h, fx=f, fy=f, cx=(w - 1) / 2.0, cy=(h - 1) / 2.0)
    return "synthetic 160x120 box on a table (DISCERN_DATA_DIR not set)", frame_pb2.Frame(
        color=frame_pb2.ColorImage(raw=frame_pb2.RawImage(width=w, height=h, format=frame_pb2.PIXEL_FORMAT_RGB8,
                                                          data=bytes(rgb))),
        color_intrinsics=intr, range_intrinsics=intr,
        range=frame_pb2.RangeData(raw_depth=frame_pb2.RawDepth(width=w, height=h,
                                                               format=frame_pb2.DEPTH_FORMAT_UINT16,
                                                               units_per_metre=1000.0, data=bytes(depth))))


def png(width, height):
    """A valid 8-bit grey PNG of zeros, compressed a block of rows at a time (never held whole)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    row = b"\0" * (1 + width)
    z, parts = zlib.compressobj(9), []
    for _ in range(height // 256):
        parts.append(z.compress(row * 256))
    parts.append(z.compress(row * (height % 256)))
    parts.append(z.flush())
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"".join(parts)) + chunk(b"IEND", b"")


# --- The well-behaved client (its own process) ---------------------------------------------------------------
def well_behaved(address):
    name, frame = good_frame()
    stub = pb_grpc.DiscernStub(channel_to(address))
    requests, responses = queue.Queue(), queue.Queue()

    def request_iterator():
        while True:
            item = requests.get()
            if item is None:
                return
            yield item

    call = stub.StreamAnalyze(request_iterator(), timeout=600)

    def read():
        try:
            for r in call:
                responses.put(r)
        except grpc.RpcError:
            pass
        responses.put(None)

    threading.Thread(target=read, daemon=True).start()
    state = {"sent": 0, "answered": 0, "errors": [], "lost": 0, "ended": False}

    def one():
        """Sends the next frame; its latency in seconds, or None when not answered within FRAME_TIMEOUT_S."""
        request = pb.StreamAnalyzeRequest(frame=frame)
        request.frame.frame_id = "wb-%d" % state["sent"]
        start = time.monotonic()
        requests.put(request)
        state["sent"] += 1
        while not state["ended"]:
            try:
                r = responses.get(timeout=max(0.0, start + FRAME_TIMEOUT_S - time.monotonic()))
            except queue.Empty:
                break
            if r is None:
                state["ended"] = True
                break
            state["answered"] += 1
            if r.result.HasField("error"):
                state["errors"].append("%s: %s" % (r.result.frame_id, r.result.error.message[:100]))
            if r.result.frame_id == request.frame.frame_id:
                return time.monotonic() - start
            # The late answer to an earlier frame that was given up on: wait on for this one.
        state["lost"] += 1
        return None

    def phase(count=None, seconds=None):
        latencies, end = [], time.monotonic() + (seconds or 0)
        while (count is not None and len(latencies) < count) or (seconds is not None and time.monotonic() < end):
            t = one()
            if t is None:  # counted as FRAME_TIMEOUT_S; the server is stuck, so stop sending
                latencies.append(FRAME_TIMEOUT_S)
                break
            latencies.append(t)
        return latencies

    report("FRAME", name)
    phase(count=WARMUP_FRAMES)
    report("SOLO", phase(count=SOLO_FRAMES))
    for line in sys.stdin:
        command = line.split()
        if command[0] == "ATTACK":
            report("ATTACK", phase(seconds=float(command[1])))
        elif command[0] == "SOLO":
            report("AFTER", phase(count=SOLO_FRAMES))
        else:
            break
    requests.put(None)
    try:
        while not state["ended"] and responses.get(timeout=FRAME_TIMEOUT_S) is not None:
            state["answered"] += 1
    except queue.Empty:
        pass
    state["code"] = call.code().name
    report("END", state)


# --- The hostile client (its own process, SCHED_IDLE) --------------------------------------------------------
def hostile(address):
    bomb_png, big_png = png(16384, 16384), png(4096, 4096)
    stats = {"bomb_bytes": len(bomb_png), "big_png_bytes": len(big_png)}
    report("READY", stats)
    sys.stdin.readline()  # GO
    attack_end = time.monotonic() + ATTACK_S

    def flood():
        """A REAL_TIME stream of tiny frames with over-long ids, written fast, read late."""
        stub = pb_grpc.DiscernStub(channel_to(address))
        pad = "x" * (FLOOD_ID_BYTES - 8)
        st = {"sent": 0, "results": 0, "dropped": 0, "bad": [], "order_ok": True, "max_id": 0}

        def requests():
            while time.monotonic() < attack_end:
                r = pb.StreamAnalyzeRequest(frame=frame_pb2.Frame(frame_id="%08d" % st["sent"] + pad,
                                                                  timestamp_ns=st["sent"]))
                if st["sent"] == 0:
                    r.options.stream_mode = pb.STREAM_MODE_REAL_TIME
                st["sent"] += 1
                yield r

        call = stub.StreamAnalyze(requests(), timeout=ATTACK_S + 60)
        last = -1
        time.sleep(2.0)  # read late
        reading_since = time.monotonic()
        try:
            for response in call:
                r = response.result
                st["results"] += 1
                st["dropped"] += r.dropped_frames_before
                st["max_id"] = max([st["max_id"], len(r.frame_id.encode())] +
                                   [len(i.encode()) for i in r.dropped_frame_ids])
                if (r.error.code != grpc.StatusCode.INVALID_ARGUMENT.value[0] or
                        "frame.frame_id: must have at most 256 bytes" not in r.error.message):
                    st["bad"].append((r.error.code, r.error.message[:120]))
                index = int(r.frame_id[:8]) if r.frame_id[:8].isdigit() else -1
                st["order_ok"] = st["order_ok"] and index > last
                last = index
                if time.monotonic() < attack_end and time.monotonic() - reading_since > 1.0:
                    time.sleep(2.0)
                    reading_since = time.monotonic()
            st["code"] = call.code().name
        except grpc.RpcError as e:
            st["code"] = e.code().name
        stats["flood"] = st

    def quadratic():
        stub = pb_grpc.DiscernStub(channel_to(address))
        w, h = 160, 120
        frame = frame_pb2.Frame(
            frame_id="quadratic",
            color=frame_pb2.ColorImage(raw=frame_pb2.RawImage(width=w, height=h, format=frame_pb2.PIXEL_FORMAT_RGB8,
                                                              data=bytes(w * h * 3))),
            color_intrinsics=frame_pb2.CameraIntrinsics(width=w, height=h, fx=131.25, fy=131.25, cx=79.5, cy=59.5),
            range=frame_pb2.RangeData(points=frame_pb2.PointSet(
                xyz=struct.pack("<fff", 0.05, -0.02, 1.2) * QUAD_POINTS)))
        request = pb.AnalyzeRequest(frame=frame, options=pb.AnalyzeOptions(
            pipelines=[scene_pb2.PIPELINE_STRUCTURE_DISCOVERY, scene_pb2.PIPELINE_TABLETOP,
                       scene_pb2.PIPELINE_HOUGH_MEAN_SHIFT]))
        calls = []
        while time.monotonic() < attack_end - QUAD_DEADLINE_S:
            start = time.monotonic()
            try:
                stub.Analyze(request, timeout=QUAD_DEADLINE_S)
                code, details = "OK", ""
            except grpc.RpcError as e:
                code, details = e.code().name, e.details() or ""
            calls.append((code, round(time.monotonic() - start, 2), details[:100]))
            time.sleep(5.0)
        stats["quadratic"] = calls

    def bombs():
        stub = pb_grpc.DiscernStub(channel_to(address))
        bomb = pb.AnalyzeRequest(frame=frame_pb2.Frame(
            frame_id="bomb", color=frame_pb2.ColorImage(encoded=frame_pb2.EncodedImage(data=bomb_png)),
            color_intrinsics=frame_pb2.CameraIntrinsics(width=16384, height=16384, fx=500, fy=500, cx=8191.5,
                                                        cy=8191.5),
            range=frame_pb2.RangeData(points=frame_pb2.PointSet(xyz=struct.pack("<fff", 0, 0, 1) * 4))))
        colour_only = pb.AnalyzeRequest(frame=frame_pb2.Frame(
            frame_id="colour-only", color=frame_pb2.ColorImage(encoded=frame_pb2.EncodedImage(data=big_png)),
            color_intrinsics=frame_pb2.CameraIntrinsics(width=4096, height=4096, fx=500, fy=500, cx=2047.5,
                                                        cy=2047.5)),
            options=pb.AnalyzeOptions(pipelines=[scene_pb2.PIPELINE_TABLETOP]))
        expected = [(bomb, "INVALID_ARGUMENT", "PNG header says 16384x16384"),
                    (colour_only, "FAILED_PRECONDITION", "frame.range: tabletop needs range data")]
        calls = []
        while time.monotonic() < attack_end:
            request, want_code, want = expected[len(calls) % 2]
            start = time.monotonic()
            try:
                stub.Analyze(request, timeout=20)
                code, details = "OK", ""
            except grpc.RpcError as e:
                code, details = e.code().name, e.details() or ""
            calls.append((request.frame.frame_id, code == want_code and want in details,
                          time.monotonic() - start, code, details[:120]))
            time.sleep(0.25)
        stats["bombs"] = calls

    def idle_streams():
        stub = pb_grpc.DiscernStub(channel_to(address))
        waves = []
        while time.monotonic() < attack_end - FIRST_MESSAGE_TIMEOUT_S - 2.0:
            release = threading.Event()

            def never():
                release.wait()
                return
                yield  # a generator that sends nothing

            calls = [stub.StreamAnalyze(never(), timeout=60) for _ in range(IDLE_WAVE)]
            opened = time.monotonic()
            results = []
            for c in calls:
                code = c.code()  # blocks until the stream ends
                results.append((code.name, c.details() or "", time.monotonic() - opened))
            release.set()
            waves.append(results)
            time.sleep(0.3)
        stats["idle"] = waves

    threads = [threading.Thread(target=t, name=t.__name__) for t in (flood, quadratic, bombs, idle_streams)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=ATTACK_S + 120)
    stats["stuck_threads"] = [t.name for t in threads if t.is_alive()]
    report("STATS", stats)
    os._exit(0)  # a stuck thread must not hold the process


if len(sys.argv) == 4 and sys.argv[1] in ("--well-behaved", "--hostile"):
    import_stubs(sys.argv[3])
    (well_behaved if sys.argv[1] == "--well-behaved" else hostile)(sys.argv[2])
    sys.exit(0)

# --- The test: stubs and the server ----------------------------------------------------------------------------
T0 = time.monotonic()
SERVER, PROTO_DIR, TEST_PROTO_DIR, WORK = sys.argv[1:5]
os.makedirs(WORK, exist_ok=True)
sys.dont_write_bytecode = True  # nothing written next to the sources
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import server_test_util as util  # noqa: E402
from server_test_util import check  # noqa: E402

STUBS = util.generate_stubs(PROTO_DIR, TEST_PROTO_DIR, WORK)
import_stubs(STUBS)
from discern_test_health import health_pb2, health_pb2_grpc  # noqa: E402


def status_kb(pid, key):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def line_of(process, tag):
    """The value of the next line `TAG <json>` the process prints (None if it ends first)."""
    for line in process.stdout:
        if line.startswith(tag + " "):
            return json.loads(line[len(tag) + 1:])
    return None


server_log = open(os.path.join(WORK, "server.log"), "w")
proc, addresses = util.start_server(SERVER, [
    "--port=0", "--model_store=:memory:", "--log_level=warning", "--worker_threads=2",
    "--max_streams_per_peer=%d" % MAX_STREAMS_PER_PEER,
    "--stream_first_message_timeout_s=%g" % FIRST_MESSAGE_TIMEOUT_S, "--metrics_port=0"], stderr=server_log)
address, metrics_address = addresses["listening"], addresses["metrics"]
channel = channel_to(address)
grpc.channel_ready_future(channel).result(timeout=20)
stub = pb_grpc.DiscernStub(channel)
health = health_pb2_grpc.HealthStub(channel)
check(health.Check(health_pb2.HealthCheckRequest(), timeout=10).status == health_pb2.HealthCheckResponse.SERVING,
      "health says SERVING at start")


def gauges():
    """The server's Prometheus gauges and counters without labels, by name."""
    try:
        with urllib.request.urlopen("http://%s/metrics" % metrics_address, timeout=5) as r:
            text = r.read().decode()
    except OSError:
        return {}
    values = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 2 and not line.startswith("#") and "{" not in parts[0]:
            values[parts[0]] = float(parts[1])
    return values


rss_samples, stream_samples = [], []
sampling = threading.Event()


def sample():
    while not sampling.wait(0.5):
        rss_samples.append(status_kb(proc.pid, "VmRSS") / 1024.0)
        stream_samples.append(gauges().get("discern_active_streams", 0))


sampler = threading.Thread(target=sample)
sampler.start()
rss_start_mb = status_kb(proc.pid, "VmRSS") / 1024.0


def idle_priority():
    """In the child before exec: only CPU time no other process wants (every thread it starts inherits it)."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(19)


def role(name, idle):
    return subprocess.Popen([sys.executable, os.path.abspath(__file__), name, address, STUBS],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            preexec_fn=idle_priority if idle else None)


hostile_proc = role("--hostile", True)
ready = line_of(hostile_proc, "READY") or {}
print("hostile client ready: PNG bomb of %s bytes for 16384 x 16384, colour-only frame with %s bytes of PNG for "
      "4096 x 4096" % (ready.get("bomb_bytes"), ready.get("big_png_bytes")), flush=True)
client = role("--well-behaved", False)
frame_name = line_of(client, "FRAME")
solo = line_of(client, "SOLO") or []
print("well-behaved client: %s, structure discovery, one frame at a time on one stream" % frame_name)
print("solo: %d frames, p50 %.1f ms, p99 %.1f ms" % (len(solo), 1000 * p50(solo), 1000 * p99(solo)), flush=True)

# --- The attack ------------------------------------------------------------------------------------------------
client.stdin.write("ATTACK %g\n" % ATTACK_S)
client.stdin.flush()
hostile_proc.stdin.write("GO\n")
hostile_proc.stdin.flush()
attacked = line_of(client, "ATTACK") or []
stats = line_of(hostile_proc, "STATS") or {}
# The solo run after the attack is measured on an idle server: what the attackers started must be over.
idle_by = time.monotonic() + IDLE_WAIT_S
while gauges().get("discern_inflight_analyses", -1) != 0 and time.monotonic() < idle_by:
    time.sleep(0.2)
busy = gauges().get("discern_inflight_analyses", -1)
check(busy == 0, "no analysis left in the server within %g s of the attack's end (%g in flight)" % (
    IDLE_WAIT_S, busy))
client.stdin.write("SOLO\n")
client.stdin.flush()
after = line_of(client, "AFTER") or []
client.stdin.write("END\n")
client.stdin.flush()
end_state = line_of(client, "END") or {}
for p in (client, hostile_proc):
    try:
        p.wait(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
sampling.set()
sampler.join()

# --- The well-behaved client's numbers -----------------------------------------------------------------------
print("under attack: %d frames in %.0f s, p50 %.1f ms, p99 %.1f ms" % (len(attacked), ATTACK_S,
                                                                      1000 * p50(attacked), 1000 * p99(attacked)))
print("solo after: %d frames, p50 %.1f ms, p99 %.1f ms" % (len(after), 1000 * p50(after), 1000 * p99(after)))
baseline = max(p99(solo), p99(after)) if solo and after else p99(solo)
check(len(solo) == SOLO_FRAMES and len(after) == SOLO_FRAMES,
      "the solo runs analysed %d and %d of %d frames" % (len(solo), len(after), SOLO_FRAMES))
check(len(attacked) > 0 and p99(attacked) <= P99_FACTOR * baseline,
      "p99 under attack %.1f ms <= %gx the solo p99 %.1f ms (the larger of before %.1f / after %.1f ms)" % (
          1000 * p99(attacked), P99_FACTOR, 1000 * baseline, 1000 * p99(solo), 1000 * p99(after)))
check(end_state.get("lost") == 0 and end_state.get("answered") == end_state.get("sent") and
      not end_state.get("errors") and end_state.get("code") == "OK",
      "every frame of the well-behaved stream answered without error, stream OK (%s sent, %s answered, %s lost, "
      "errors %s, %s)" % (end_state.get("sent"), end_state.get("answered"), end_state.get("lost"),
                          (end_state.get("errors") or [])[:2], end_state.get("code")))

# --- The hostile calls -----------------------------------------------------------------------------------------
check(not stats.get("stuck_threads"), "every hostile thread ended (stuck: %s)" % stats.get("stuck_threads"))
fl = stats.get("flood", {})
print("flood: %s frames written (%.0f MB of ids, %.0f frames/s), %s results, %s reported dropped, ids back of at "
      "most %s bytes" % (fl.get("sent"), fl.get("sent", 0) * FLOOD_ID_BYTES / 1e6, fl.get("sent", 0) / ATTACK_S,
                         fl.get("results"), fl.get("dropped"), fl.get("max_id")))
check(fl.get("code") == "OK", "flood: the stream ends OK (%s)" % fl.get("code"))
check(fl.get("sent", 0) > 0 and fl.get("results", 0) + fl.get("dropped", 0) == fl.get("sent"),
      "flood: results + reported drops = frames written (%s + %s = %s)" % (fl.get("results"), fl.get("dropped"),
                                                                          fl.get("sent")))
check(not fl.get("bad"), "flood: every result is INVALID_ARGUMENT naming frame.frame_id (%d not: %s)" % (
    len(fl.get("bad", [])), fl.get("bad", [])[:2]))
check(fl.get("order_ok", False) and 0 < fl.get("max_id", 0) <= 256,
      "flood: results in frame order, ids cut to at most 256 bytes")

quad = stats.get("quadratic", [])
print("quadratic cloud (%d identical points): %s" % (QUAD_POINTS, quad))
check(len(quad) > 0 and all(c[0] in ("OK", "RESOURCE_EXHAUSTED") for c in quad),
      "quadratic cloud: every call answered OK or RESOURCE_EXHAUSTED within its %g s deadline" % QUAD_DEADLINE_S)

bombs = stats.get("bombs", [])
wrong_bombs = [b for b in bombs if not b[1]]
print("bombs and colour-only frames: %d calls, slowest answer %.1f ms" % (
    len(bombs), 1000 * max([b[2] for b in bombs] or [0])))
check(len(bombs) > 0 and not wrong_bombs, "bombs and colour-only frames: INVALID_ARGUMENT naming the PNG header / "
      "frame.range (%d not: %s)" % (len(wrong_bombs), wrong_bombs[:2]))

waves = stats.get("idle", [])
admitted = [sum(1 for r in w if r[0] != "RESOURCE_EXHAUSTED") for w in waves]
ends = [r[2] for w in waves for r in w if r[0] == "DEADLINE_EXCEEDED"]
wrong_idle = [r for w in waves for r in w if not (
    (r[0] == "RESOURCE_EXHAUSTED" and "max_streams_per_peer" in r[1]) or
    (r[0] == "DEADLINE_EXCEEDED" and "stream_first_message_timeout_s" in r[1]))]
print("idle streams: %d waves of %d, admitted per wave %s, the admitted ended after %.1f-%.1f s" % (
    len(waves), IDLE_WAVE, admitted, min(ends or [0]), max(ends or [0])))
check(len(waves) > 0 and not wrong_idle, "idle streams: RESOURCE_EXHAUSTED naming max_streams_per_peer or "
      "DEADLINE_EXCEEDED naming stream_first_message_timeout_s (%d not: %s)" % (len(wrong_idle), wrong_idle[:2]))
check(len(waves) > 0 and all(a < IDLE_WAVE for a in admitted),
      "idle streams: every wave met the per-peer limit (RESOURCE_EXHAUSTED for %s of %d)" % (
          [IDLE_WAVE - a for a in admitted], IDLE_WAVE))
print("open streams (discern_active_streams, sampled every 0.5 s): at most %d" % max(stream_samples or [0]))
check(0 < max(stream_samples or [0]) <= MAX_STREAMS_PER_PEER,
      "never more than max_streams_per_peer = %d streams open" % MAX_STREAMS_PER_PEER)
dropped_total = gauges().get("discern_dropped_frames_total")
check(dropped_total == fl.get("dropped"), "the server's discern_dropped_frames_total (%s) = the drops the flood "
      "stream was told about (%s)" % (dropped_total, fl.get("dropped")))

# --- The server after ------------------------------------------------------------------------------------------
check(proc.poll() is None, "server still running")
try:
    serving = health.Check(health_pb2.HealthCheckRequest(), timeout=10).status
except grpc.RpcError as e:
    serving = e.code()
check(serving == health_pb2.HealthCheckResponse.SERVING, "health says SERVING after the attack (%s)" % serving)
_, normal = good_frame()
try:
    result = stub.Analyze(pb.AnalyzeRequest(frame=normal), timeout=30).result
    check(not result.HasField("error") and len(result.structures) > 0,
          "a normal Analyze after the attack is answered (%d structures)" % len(result.structures))
except grpc.RpcError as e:
    check(False, "a normal Analyze after the attack is answered (%s %s)" % (e.code().name, e.details()[:100]))
hwm_mb = status_kb(proc.pid, "VmHWM") / 1024.0
print("server resident memory: %.0f MiB at start, sampled VmRSS peak %.0f MiB, VmHWM %.0f MiB" % (
    rss_start_mb, max(rss_samples or [0]), hwm_mb))
check(0 < hwm_mb <= RSS_BOUND_MB, "server VmHWM %.0f MiB <= %d MiB" % (hwm_mb, RSS_BOUND_MB))

check(util.stop_server(proc) == 0, "SIGTERM -> exit status 0")
print("total %.0f s" % (time.monotonic() - T0))
util.finish()
