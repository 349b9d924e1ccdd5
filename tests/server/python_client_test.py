#!/usr/bin/env python3
"""A foreign client: Python grpcio with stubs generated from proto/discern/v1 by grpc_tools at test time.

Starts discern-server with TLS + mutual TLS (a throwaway CA and certificates made with openssl here) and bearer
token auth, then checks: the health service answers SERVING; Analyze on a frame built here (a red box on a
tilted table, raw RGB8 + UINT16 depth) returns the box as a structure above a supporting plane; and the
refusals: no token -> UNAUTHENTICATED, wrong token -> PERMISSION_DENIED, no client certificate and plaintext
-> the connection fails (UNAVAILABLE). Finally SIGTERM ends the server with exit status 0.

Usage: python_client_test.py SERVER_BINARY PROTO_DIR TEST_PROTO_DIR WORK_DIR
"""

import array
import math
import os
import subprocess
import sys

SERVER, PROTO_DIR, TEST_PROTO_DIR, WORK = sys.argv[1:5]
os.makedirs(WORK, exist_ok=True)
sys.dont_write_bytecode = True  # nothing written next to the sources
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import server_test_util as util  # noqa: E402
from server_test_util import check  # noqa: E402

util.generate_stubs(PROTO_DIR, TEST_PROTO_DIR, WORK)

import grpc  # noqa: E402
from discern.v1 import discern_service_pb2 as pb  # noqa: E402
from discern.v1 import discern_service_pb2_grpc as pb_grpc  # noqa: E402
from discern.v1 import frame_pb2  # noqa: E402
from discern.v1 import scene_pb2  # noqa: E402
from discern_test_health import health_pb2, health_pb2_grpc  # noqa: E402


def sh(*cmd):
    subprocess.run(cmd, check=True, cwd=WORK, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


# --- Throwaway PKI -------------------------------------------------------------------------------------------
sh("openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "1",
   "-subj", "/CN=discern test CA")
with open(os.path.join(WORK, "san.cnf"), "w") as f:
    f.write("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
for name in ("server", "client"):
    sh("openssl", "req", "-newkey", "rsa:2048", "-nodes", "-keyout", name + ".key", "-out", name + ".csr",
       "-subj", "/CN=" + ("localhost" if name == "server" else "discern test client"))
    sh("openssl", "x509", "-req", "-in", name + ".csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
       "-out", name + ".pem", "-days", "1", "-extfile", "san.cnf")


def read(name):
    with open(os.path.join(WORK, name), "rb") as f:
        return f.read()


# --- The server ----------------------------------------------------------------------------------------------
store = os.path.join(WORK, "models.db")
if os.path.exists(store):
    os.remove(store)
proc, addresses = util.start_server(SERVER, ["--port=0", "--model_store=" + store, "--log_level=warning",
                                            "--tls_cert_file=" + os.path.join(WORK, "server.pem"),
                                            "--tls_key_file=" + os.path.join(WORK, "server.key"),
                                            "--tls_client_ca_file=" + os.path.join(WORK, "ca.pem"),
                                            "--auth_tokens=python-token"])
address = addresses["listening"]

mtls = grpc.ssl_channel_credentials(root_certificates=read("ca.pem"), private_key=read("client.key"),
                                    certificate_chain=read("client.pem"))
options = [("grpc.max_receive_message_length", 64 << 20), ("grpc.max_send_message_length", 64 << 20)]
channel = grpc.secure_channel(address, mtls, options=options)
grpc.channel_ready_future(channel).result(timeout=20)
stub = pb_grpc.DiscernStub(channel)
token = [("authorization", "Bearer python-token")]

# --- Health ----------------------------------------------------------------------------------------------------
health = health_pb2_grpc.HealthStub(channel)
check(health.Check(health_pb2.HealthCheckRequest(), timeout=10).status == health_pb2.HealthCheckResponse.SERVING,
      "grpc.health.v1 Check says SERVING over mutual TLS")

# --- A frame built here: a red box on a grey table seen from 0.6 m above, pitched 40 degrees down -------------
W, H, F = 160, 120, 131.25
CX, CY = (W - 1) / 2.0, (H - 1) / 2.0
PITCH, HEIGHT = math.radians(40.0), 0.6
rgb = bytearray(W * H * 3)
depth = array.array("H", [0] * (W * H))
box_u, box_v = (66, 94), (40, 72)
front_depth = HEIGHT / (math.cos(PITCH) * (box_v[1] - CY) / F + math.sin(PITCH))
for v in range(H):
    for u in range(W):
        i = v * W + u
        if box_u[0] <= u <= box_u[1] and box_v[0] <= v <= box_v[1]:
            z = front_depth
            r, g, b = 200, 30, 30
        else:
            denom = math.cos(PITCH) * (v - CY) / F + math.sin(PITCH)
            z = HEIGHT / denom if denom > 0.05 else 0.0
            shade = 120 + ((u // 8 + v // 8) % 2) * 20
            r, g, b = shade, shade, shade
        depth[i] = int(round(z * 1000.0)) if 0.0 < z < 6.0 else 0
        rgb[3 * i:3 * i + 3] = bytes((r, g, b))
if sys.byteorder != "little":
    depth.byteswap()
intr = frame_pb2.CameraIntrinsics(width=W, height=H, fx=F, fy=F, cx=CX, cy=CY)
frame = frame_pb2.Frame(
    frame_id="python-0", timestamp_ns=42,
    color=frame_pb2.ColorImage(raw=frame_pb2.RawImage(width=W, height=H, format=frame_pb2.PIXEL_FORMAT_RGB8,
                                                      data=bytes(rgb))),
    color_intrinsics=intr, range_intrinsics=intr,
    range=frame_pb2.RangeData(raw_depth=frame_pb2.RawDepth(width=W, height=H, format=frame_pb2.DEPTH_FORMAT_UINT16,
                                                           units_per_metre=1000.0, data=depth.tobytes())))
opts = pb.AnalyzeOptions(pipelines=[scene_pb2.PIPELINE_TABLETOP],
                         parameters={"tabletop.min_cluster_pixels": 50, "tabletop.min_cluster_points": 10})
opts.include_label_image.value = True
request = pb.AnalyzeRequest(frame=frame, options=opts)

# --- Analyze ---------------------------------------------------------------------------------------------------
response = stub.Analyze(request, metadata=token, timeout=60)
result = response.result
check(result.frame_id == "python-0" and result.timestamp_ns == 42, "Analyze echoes frame_id and timestamp_ns")
check(any(p.role == scene_pb2.PLANE_ROLE_SUPPORT for p in result.planes), "Analyze finds the supporting table plane")
check(len(result.structures) >= 1, "Analyze returns the box as a structure (%d structures)" % len(result.structures))
if result.structures:
    s = result.structures[0]
    counts = list(s.mask.counts)
    check(sum(counts) == W * H and s.mask.height == H and s.mask.width == W,
          "the mask is a COCO RLE over the whole image (counts sum to h*w)")
    inside = sum(counts[1::2])
    check(inside == s.pixel_count, "RLE ones (%d) equal pixel_count (%d)" % (inside, s.pixel_count))
    overlap = 0
    pos = 0
    for k, n in enumerate(counts):  # column-major: index = x * H + y
        if k % 2 == 1:
            for idx in range(pos, pos + n):
                x, y = divmod(idx, H)
                overlap += box_u[0] <= x <= box_u[1] and box_v[0] <= y <= box_v[1]
        pos += n
    check(inside > 0 and overlap / inside > 0.8, "the best structure lies on the box (%d of %d pixels)" %
          (overlap, inside))
check(result.label_image_png[:8] == b"\x89PNG\r\n\x1a\n", "the scene label image is PNG bytes")
check([t.stage for t in result.timings][-1] == "total", "timings end with total")

info = stub.GetServerInfo(pb.GetServerInfoRequest(), metadata=token, timeout=10)
check(info.tls and info.token_auth, "GetServerInfo reports TLS and token auth")

# --- Refusals --------------------------------------------------------------------------------------------------
def code_of(call):
    try:
        call()
        return grpc.StatusCode.OK
    except grpc.RpcError as e:
        return e.code()


check(code_of(lambda: stub.Analyze(request, timeout=20)) == grpc.StatusCode.UNAUTHENTICATED,
      "no token -> UNAUTHENTICATED")
check(code_of(lambda: stub.Analyze(request, metadata=[("authorization", "Bearer nope")], timeout=20)) ==
      grpc.StatusCode.PERMISSION_DENIED, "wrong token -> PERMISSION_DENIED")
bad_frame = pb.AnalyzeRequest()
bad_frame.CopyFrom(request)
bad_frame.frame.color_intrinsics.fx = 0
try:
    stub.Analyze(bad_frame, metadata=token, timeout=20)
    check(False, "fx = 0 -> INVALID_ARGUMENT")
except grpc.RpcError as e:
    check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and "color_intrinsics.fx" in e.details(),
          "fx = 0 -> INVALID_ARGUMENT naming frame.color_intrinsics.fx")

tls_only = grpc.secure_channel(address, grpc.ssl_channel_credentials(root_certificates=read("ca.pem")))
check(code_of(lambda: pb_grpc.DiscernStub(tls_only).GetServerInfo(pb.GetServerInfoRequest(), metadata=token,
                                                                   timeout=5)) == grpc.StatusCode.UNAVAILABLE,
      "no client certificate (mutual TLS) -> the handshake fails (UNAVAILABLE)")
plain = grpc.insecure_channel(address)
check(code_of(lambda: pb_grpc.DiscernStub(plain).GetServerInfo(pb.GetServerInfoRequest(), metadata=token,
                                                                timeout=5)) == grpc.StatusCode.UNAVAILABLE,
      "plaintext to the TLS port -> UNAVAILABLE")

# --- Shutdown --------------------------------------------------------------------------------------------------
check(util.stop_server(proc) == 0, "SIGTERM -> exit status 0")
util.finish()
