// Writes ROS 2 recordings of known frames with implementations that are not discern's: MCAP through
// @mcap/core's McapWriter (chunks compressed by @foxglove/wasm-zstd and lz4js), CDR through
// @foxglove/rosmsg2-serialization (little endian, from the message definitions) and @foxglove/cdr's CdrWriter
// (big endian), rosbag2 .db3 through @foxglove/sql.js (SQLite compiled to WebAssembly).
//
//   node write_recordings.js SPEC.json
//
// SPEC.json (written by tests/core/io/recording_test.cc):
//   { "width": 64, "height": 48, "color_k": [fx, fy, cx, cy], "depth_k": [fx, fy, cx, cy],
//     "frames": [ { "stamp_ns": "1305031102175304000", "rgb": "f0.rgb", "depth_m": "f0.f32",
//                   "rgb_png": "f0.png", "depth_mm_png": "f0_mm.png", "xyz": "f0.xyz" }, ... ],
//     "outputs": [ { "path": "out.mcap", "variant": "zstd_raw" }, ... ] }
// Files are relative to SPEC.json's folder: rgb is width*height*3 bytes (R G B), depth_m float32 little endian
// metres, xyz float32 little endian x y z per pixel (NaN = no point), the PNGs as discern would read them.
// Variants (each documented at its writer below): zstd_raw, lz4_bgr_mm_be, plain_unindexed_compressed,
// cloud_fields, cloud_unorganized, cloud_xyz, tf_depth, db3, cut.
"use strict";

const fs = require("fs");
const path = require("path");
const { McapWriter } = require("@mcap/core");
const { parse: parseMessageDefinition } = require("@foxglove/rosmsg");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const { CdrWriter, EncapsulationKind } = require("@foxglove/cdr");
const zstd = require("@foxglove/wasm-zstd");
const lz4js = require("lz4js");

const HEADER = `builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec`;

const SEP = "\n================================================================================\n";

// ROS 2 message definitions as rosbag2 stores them in MCAP schemas ("ros2msg").
const DEFINITIONS = {
  "sensor_msgs/msg/Image": `std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data${SEP}MSG: std_msgs/Header
${HEADER}`,
  "sensor_msgs/msg/CompressedImage": `std_msgs/Header header
string format
uint8[] data${SEP}MSG: std_msgs/Header
${HEADER}`,
  "sensor_msgs/msg/CameraInfo": `std_msgs/Header header
uint32 height
uint32 width
string distortion_model
float64[] d
float64[9] k
float64[9] r
float64[12] p
uint32 binning_x
uint32 binning_y
sensor_msgs/RegionOfInterest roi${SEP}MSG: std_msgs/Header
${HEADER}${SEP}MSG: sensor_msgs/RegionOfInterest
uint32 x_offset
uint32 y_offset
uint32 height
uint32 width
bool do_rectify`,
  "sensor_msgs/msg/PointCloud2": `std_msgs/Header header
uint32 height
uint32 width
sensor_msgs/PointField[] fields
bool is_bigendian
uint32 point_step
uint32 row_step
uint8[] data
bool is_dense${SEP}MSG: std_msgs/Header
${HEADER}${SEP}MSG: sensor_msgs/PointField
string name
uint32 offset
uint8 datatype
uint32 count`,
  "tf2_msgs/msg/TFMessage": `geometry_msgs/TransformStamped[] transforms${SEP}MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
geometry_msgs/Transform transform${SEP}MSG: std_msgs/Header
${HEADER}${SEP}MSG: geometry_msgs/Transform
geometry_msgs/Vector3 translation
geometry_msgs/Quaternion rotation${SEP}MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z${SEP}MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w`,
};

const writers = {};
function cdrLittleEndian(type, message) {
  if (!writers[type]) writers[type] = new MessageWriter(parseMessageDefinition(DEFINITIONS[type], { ros2: true }));
  return writers[type].writeMessage(message);
}

function stampOf(ns) {
  const n = BigInt(ns);
  return { sec: Number(n / 1000000000n), nanosec: Number(n % 1000000000n) };
}

function header(ns, frameId) {
  return { stamp: stampOf(ns), frame_id: frameId };
}

function cameraInfo(spec, k, ns, frameId) {
  const [fx, fy, cx, cy] = k;
  return {
    header: header(ns, frameId),
    height: spec.height,
    width: spec.width,
    distortion_model: "plumb_bob",
    d: [0, 0, 0, 0, 0],
    k: [fx, 0, cx, 0, fy, cy, 0, 0, 1],
    r: [1, 0, 0, 0, 1, 0, 0, 0, 1],
    p: [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0],
    binning_x: 0,
    binning_y: 0,
    roi: { x_offset: 0, y_offset: 0, height: 0, width: 0, do_rectify: false },
  };
}

// sensor_msgs/Image in big-endian CDR, field by field with @foxglove/cdr (alignment counted from the end of
// the encapsulation header, strings with their NUL).
function imageBigEndian(ns, frameId, height, width, encoding, step, data) {
  const w = new CdrWriter({ kind: EncapsulationKind.CDR_BE, size: data.length + 256 });
  const s = stampOf(ns);
  w.int32(s.sec).uint32(s.nanosec).string(frameId);
  w.uint32(height).uint32(width).string(encoding).uint8(1).uint32(step);
  w.sequenceLength(data.length);
  w.uint8Array(data, false);
  return w.data;
}

function cameraInfoBigEndian(spec, k, ns, frameId) {
  const m = cameraInfo(spec, k, ns, frameId);
  const w = new CdrWriter({ kind: EncapsulationKind.CDR_BE });
  w.int32(m.header.stamp.sec).uint32(m.header.stamp.nanosec).string(frameId);
  w.uint32(m.height).uint32(m.width).string(m.distortion_model);
  w.sequenceLength(m.d.length);
  for (const v of m.d) w.float64(v);
  for (const v of m.k) w.float64(v);
  for (const v of m.r) w.float64(v);
  for (const v of m.p) w.float64(v);
  w.uint32(0).uint32(0).uint32(0).uint32(0).uint32(0).uint32(0).uint8(0);
  return w.data;
}

class Recorder {
  constructor(options) {
    this.chunks = [];
    this.writer = new McapWriter({
      writable: {
        position: () => BigInt(this.chunks.reduce((n, c) => n + c.length, 0)),
        write: async (buffer) => {
          this.chunks.push(Buffer.from(buffer));
        },
      },
      ...options,
    });
    this.channels = {};
    this.sequence = 0;
  }
  async start() {
    await this.writer.start({ profile: "ros2", library: "discern tests (@mcap/core)" });
  }
  async channel(topic, type) {
    if (this.channels[topic] === undefined) {
      const schemaId = await this.writer.registerSchema({
        name: type,
        encoding: "ros2msg",
        data: new TextEncoder().encode(DEFINITIONS[type]),
      });
      this.channels[topic] = await this.writer.registerChannel({
        topic,
        messageEncoding: "cdr",
        schemaId,
        metadata: new Map(),
      });
    }
    return this.channels[topic];
  }
  async add(topic, type, ns, data) {
    const channelId = await this.channel(topic, type);
    await this.writer.addMessage({
      channelId,
      sequence: this.sequence++,
      logTime: BigInt(ns),
      publishTime: BigInt(ns),
      data,
    });
  }
  async finish(file) {
    await this.writer.end();
    fs.writeFileSync(file, Buffer.concat(this.chunks));
  }
}

function zstdChunk(data) {
  return { compression: "zstd", compressedData: zstd.compress(data, 3) };
}

function lz4Chunk(data) {
  return { compression: "lz4", compressedData: Uint8Array.from(lz4js.compress(data)) };
}

function read(dir, name) {
  return fs.readFileSync(path.join(dir, name));
}

// A depth image in millimetres (16UC1) from the float metres.
function depthMm(f32) {
  const out = Buffer.alloc((f32.length / 4) * 2);
  for (let i = 0; i < f32.length / 4; i++) out.writeUInt16LE(Math.round(f32.readFloatLE(4 * i) * 1000), 2 * i);
  return out;
}

function rgbToBgr(rgb) {
  const out = Buffer.from(rgb);
  for (let i = 0; i < out.length; i += 3) {
    out[i] = rgb[i + 2];
    out[i + 2] = rgb[i];
  }
  return out;
}

function mono(rgb) {
  const out = Buffer.alloc(rgb.length / 3);
  for (let i = 0; i < out.length; i++) out[i] = rgb[3 * i + 1];
  return out;
}

// zstd_raw: chunked (zstd) and indexed, RealSense names, rgb8 + 32FC1 aligned depth, CameraInfo for both,
// little-endian CDR. Also the messages of the db3 variant.
function rawMessages(spec, dir) {
  const messages = [];
  spec.frames.forEach((f, i) => {
    const rgb = read(dir, f.rgb);
    const depth = read(dir, f.depth_m);
    const color = "camera_color_optical_frame";
    if (i === 0) {
      messages.push(["/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", f.stamp_ns,
        cdrLittleEndian("sensor_msgs/msg/CameraInfo", cameraInfo(spec, spec.color_k, f.stamp_ns, color))]);
      messages.push(["/camera/aligned_depth_to_color/camera_info", "sensor_msgs/msg/CameraInfo", f.stamp_ns,
        cdrLittleEndian("sensor_msgs/msg/CameraInfo", cameraInfo(spec, spec.depth_k, f.stamp_ns, color))]);
    }
    messages.push(["/camera/color/image_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/Image", {
        header: header(f.stamp_ns, color), height: spec.height, width: spec.width, encoding: "rgb8",
        is_bigendian: 0, step: spec.width * 3, data: rgb,
      })]);
    // Depth 3 ms after colour, as a separate sensor would stamp it.
    const depthNs = (BigInt(f.stamp_ns) + 3000000n).toString();
    messages.push(["/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", depthNs,
      cdrLittleEndian("sensor_msgs/msg/Image", {
        header: header(depthNs, color), height: spec.height, width: spec.width, encoding: "32FC1",
        is_bigendian: 0, step: spec.width * 4, data: depth,
      })]);
  });
  return messages;
}

async function writeZstdRaw(spec, dir, file) {
  const r = new Recorder({ useChunks: true, chunkSize: 64 * 1024, compressChunk: zstdChunk });
  await r.start();
  for (const [topic, type, ns, data] of rawMessages(spec, dir)) await r.add(topic, type, ns, data);
  await r.finish(file);
}

// lz4_bgr_mm_be: lz4 chunks, big-endian CDR; bgr8 colour with row padding (step > width * 3), 16UC1 depth in
// millimetres; decoys the automatic choice must pass over: an infrared mono8 image, a depth image that is not
// aligned, and a topic of another encoding.
async function writeLz4BgrMmBe(spec, dir, file) {
  const r = new Recorder({ useChunks: true, chunkSize: 32 * 1024, compressChunk: lz4Chunk });
  await r.start();
  const color = "color_frame";
  for (const f of spec.frames) {
    const rgb = read(dir, f.rgb);
    const bgr = rgbToBgr(rgb);
    const step = spec.width * 3 + 5;
    const padded = Buffer.alloc(step * spec.height, 0xab);
    for (let y = 0; y < spec.height; y++) bgr.copy(padded, y * step, y * spec.width * 3, (y + 1) * spec.width * 3);
    await r.add("/cam/infra1/image_rect_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      imageBigEndian(f.stamp_ns, "infra", spec.height, spec.width, "mono8", spec.width, mono(rgb)));
    await r.add("/cam/color/image_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      imageBigEndian(f.stamp_ns, color, spec.height, spec.width, "bgr8", step, padded));
    const mmLe = depthMm(read(dir, f.depth_m));
    const mmBe = Buffer.alloc(mmLe.length);
    for (let i = 0; i < mmLe.length; i += 2) mmBe.writeUInt16BE(mmLe.readUInt16LE(i), i);
    const unaligned = Buffer.alloc(mmBe.length);  // all zero: must not be chosen
    await r.add("/cam/depth/image_rect_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      imageBigEndian(f.stamp_ns, "depth_frame", spec.height, spec.width, "16UC1", spec.width * 2, unaligned));
    await r.add("/cam/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      imageBigEndian(f.stamp_ns, color, spec.height, spec.width, "16UC1", spec.width * 2, mmBe));
  }
  await r.add("/cam/color/camera_info", "sensor_msgs/msg/CameraInfo", spec.frames[0].stamp_ns,
    cameraInfoBigEndian(spec, spec.color_k, spec.frames[0].stamp_ns, color));
  // Something that is not a ROS message.
  const other = await r.writer.registerChannel({ topic: "/diagnostics_json", messageEncoding: "json", schemaId: 0,
    metadata: new Map() });
  await r.writer.addMessage({ channelId: other, sequence: 0, logTime: 1n, publishTime: 1n,
    data: new TextEncoder().encode("{}") });
  await r.finish(file);
}

// plain_unindexed_compressed: no chunks, no summary, no indexes (what a crashed or streaming recorder leaves);
// CompressedImage colour (PNG) and compressedDepth depth (12-byte header + 16-bit PNG in millimetres).
async function writePlainUnindexedCompressed(spec, dir, file) {
  const r = new Recorder({
    useChunks: false, useStatistics: false, useSummaryOffsets: false, useMessageIndex: false,
    useChunkIndex: false, useAttachmentIndex: false, useMetadataIndex: false, repeatSchemas: false,
    repeatChannels: false,
  });
  await r.start();
  for (const f of spec.frames) {
    await r.add("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/CompressedImage", {
        header: header(f.stamp_ns, "camera_color_optical_frame"), format: "rgb8; png compressed rgb8",
        data: read(dir, f.rgb_png),
      }));
    const configHeader = Buffer.alloc(12);
    configHeader.writeInt32LE(1, 0);  // PNG
    const depthNs = (BigInt(f.stamp_ns) + 1000000n).toString();
    await r.add("/camera/aligned_depth_to_color/image_raw/compressedDepth", "sensor_msgs/msg/CompressedImage",
      depthNs, cdrLittleEndian("sensor_msgs/msg/CompressedImage", {
        header: header(depthNs, "camera_color_optical_frame"), format: "16UC1; compressedDepth png",
        data: Buffer.concat([configHeader, read(dir, f.depth_mm_png)]),
      }));
  }
  await r.finish(file);
}

// cloud_fields: an organized PointCloud2 alone, fields out of order with padding: rgb (FLOAT32-packed) at 0,
// z at 8, y at 12, x as FLOAT64 at 16, point_step 32, row_step with 8 bytes of padding per row.
async function writeCloudFields(spec, dir, file) {
  const r = new Recorder({ useChunks: true, compressChunk: zstdChunk });
  await r.start();
  for (const f of spec.frames) {
    const rgb = read(dir, f.rgb);
    const xyz = read(dir, f.xyz);
    const n = spec.width * spec.height;
    const pointStep = 32;
    const rowStep = spec.width * pointStep + 8;
    const data = Buffer.alloc(rowStep * spec.height, 0xcd);
    for (let i = 0; i < n; i++) {
      const x = i % spec.width, y = Math.floor(i / spec.width);
      const o = y * rowStep + x * pointStep;
      const packed = (rgb[3 * i] << 16) | (rgb[3 * i + 1] << 8) | rgb[3 * i + 2];
      data.writeUInt32LE(packed >>> 0, o);
      data.writeFloatLE(xyz.readFloatLE(12 * i + 8), o + 8);
      data.writeFloatLE(xyz.readFloatLE(12 * i + 4), o + 12);
      data.writeDoubleLE(xyz.readFloatLE(12 * i), o + 16);
    }
    await r.add("/camera/depth/color/points", "sensor_msgs/msg/PointCloud2", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/PointCloud2", {
        header: header(f.stamp_ns, "camera_color_optical_frame"), height: spec.height, width: spec.width,
        fields: [
          { name: "rgb", offset: 0, datatype: 7, count: 1 },
          { name: "z", offset: 8, datatype: 7, count: 1 },
          { name: "y", offset: 12, datatype: 7, count: 1 },
          { name: "x", offset: 16, datatype: 8, count: 1 },
        ],
        is_bigendian: false, point_step: pointStep, row_step: rowStep, data, is_dense: false,
      }));
  }
  await r.finish(file);
}

// cloud_unorganized, cloud_xyz: the pixels with a point as an unorganized PointCloud2 alone (height 1, width =
// the point count, in row-major pixel order): x y z FLOAT32 at 0, 4, 8 and, in cloud_unorganized, rgb
// (FLOAT32-packed) at 12; cloud_xyz has no colour field, as a LiDAR's or a depth camera's points.
async function writeUnorganizedCloud(spec, dir, file, withRgb) {
  const r = new Recorder({ useChunks: true, compressChunk: zstdChunk });
  await r.start();
  for (const f of spec.frames) {
    const rgb = read(dir, f.rgb);
    const xyz = read(dir, f.xyz);
    const n = spec.width * spec.height;
    const pointStep = withRgb ? 16 : 12;
    const points = [];
    for (let i = 0; i < n; i++) if (!Number.isNaN(xyz.readFloatLE(12 * i + 8))) points.push(i);
    const data = Buffer.alloc(points.length * pointStep);
    points.forEach((i, k) => {
      const o = k * pointStep;
      for (let c = 0; c < 3; c++) data.writeFloatLE(xyz.readFloatLE(12 * i + 4 * c), o + 4 * c);
      if (withRgb) data.writeUInt32LE(((rgb[3 * i] << 16) | (rgb[3 * i + 1] << 8) | rgb[3 * i + 2]) >>> 0, o + 12);
    });
    const fields = [
      { name: "x", offset: 0, datatype: 7, count: 1 },
      { name: "y", offset: 4, datatype: 7, count: 1 },
      { name: "z", offset: 8, datatype: 7, count: 1 },
    ];
    if (withRgb) fields.push({ name: "rgb", offset: 12, datatype: 7, count: 1 });
    await r.add("/points", "sensor_msgs/msg/PointCloud2", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/PointCloud2", {
        header: header(f.stamp_ns, "camera_color_optical_frame"), height: 1, width: points.length, fields,
        is_bigendian: false, point_step: pointStep, row_step: points.length * pointStep, data, is_dense: true,
      }));
  }
  await r.finish(file);
}

// tf_depth: depth in its own frame, joined to colour through /tf_static: camera_link -> camera_depth_frame
// (translation 0.015 0 0) and camera_link -> camera_color_frame (translation 0 0.025 0, rotated 90 degrees about
// z), published as two TFMessages.
async function writeTfDepth(spec, dir, file) {
  const r = new Recorder({ useChunks: true, compressChunk: zstdChunk });
  await r.start();
  const s = Math.SQRT1_2;
  const t0 = spec.frames[0].stamp_ns;
  await r.add("/tf_static", "tf2_msgs/msg/TFMessage", t0, cdrLittleEndian("tf2_msgs/msg/TFMessage", {
    transforms: [{
      header: header(t0, "camera_link"), child_frame_id: "camera_depth_frame",
      transform: { translation: { x: 0.015, y: 0, z: 0 }, rotation: { x: 0, y: 0, z: 0, w: 1 } },
    }],
  }));
  await r.add("/tf_static", "tf2_msgs/msg/TFMessage", t0, cdrLittleEndian("tf2_msgs/msg/TFMessage", {
    transforms: [{
      header: header(t0, "camera_link"), child_frame_id: "camera_color_frame",
      transform: { translation: { x: 0, y: 0.025, z: 0 }, rotation: { x: 0, y: 0, z: s, w: s } },
    }],
  }));
  for (const f of spec.frames) {
    await r.add("/camera/color/image_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/Image", {
        header: header(f.stamp_ns, "camera_color_frame"), height: spec.height, width: spec.width,
        encoding: "rgb8", is_bigendian: 0, step: spec.width * 3, data: read(dir, f.rgb),
      }));
    await r.add("/camera/depth/image_rect_raw", "sensor_msgs/msg/Image", f.stamp_ns,
      cdrLittleEndian("sensor_msgs/msg/Image", {
        header: header(f.stamp_ns, "/camera_depth_frame"), height: spec.height, width: spec.width,
        encoding: "32FC1", is_bigendian: 0, step: spec.width * 4, data: read(dir, f.depth_m),
      }));
  }
  await r.finish(file);
}

// cut: zstd_raw's recording with its last 40% cut off (a recorder killed mid-write).
async function writeCut(spec, dir, file) {
  const full = file + ".full";
  await writeZstdRaw(spec, dir, full);
  const bytes = fs.readFileSync(full);
  fs.writeFileSync(file, bytes.subarray(0, Math.floor(bytes.length * 0.6)));
  fs.unlinkSync(full);
}

// db3: zstd_raw's messages in a rosbag2 sqlite3 database, with metadata.yaml beside it when the output is
// a folder (path without .db3).
async function writeDb3(spec, dir, file) {
  const initSqlJs = require("@foxglove/sql.js");
  // The WebAssembly binary is handed over as bytes: node's fetch() cannot load a file path.
  const SQL = await initSqlJs({
    wasmBinary: fs.readFileSync(require.resolve("@foxglove/sql.js/dist/sql-wasm.wasm")),
  });
  const db = new SQL.Database();
  db.run(`CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
          CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
          CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                              serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                              type_description_hash TEXT NOT NULL);
          CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                                data BLOB NOT NULL);
          CREATE INDEX timestamp_idx ON messages (timestamp ASC);
          INSERT INTO schema VALUES (4, 'humble');`);
  const topicIds = {};
  let id = 0;
  // Messages inserted out of time order: the reader orders them.
  const messages = rawMessages(spec, dir).reverse();
  for (const [topic, type, ns, data] of messages) {
    if (topicIds[topic] === undefined) {
      topicIds[topic] = ++id;
      db.run("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '', '')", [id, topic, type]);
    }
    db.run("INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", [topicIds[topic], ns, data]);
  }
  const bytes = Buffer.from(db.export());
  db.close();
  if (file.endsWith(".db3")) {
    fs.writeFileSync(file, bytes);
  } else {
    fs.mkdirSync(file, { recursive: true });
    fs.writeFileSync(path.join(file, "run_0.db3"), bytes);
    fs.writeFileSync(path.join(file, "metadata.yaml"), `rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  relative_file_paths:
    - run_0.db3
  duration:
    nanoseconds: 0
  starting_time:
    nanoseconds_since_epoch: ${spec.frames[0].stamp_ns}
  message_count: ${messages.length}
  compression_format: ""
  compression_mode: ""
`);
  }
}

const VARIANTS = {
  zstd_raw: writeZstdRaw,
  lz4_bgr_mm_be: writeLz4BgrMmBe,
  plain_unindexed_compressed: writePlainUnindexedCompressed,
  cloud_fields: writeCloudFields,
  cloud_unorganized: (spec, dir, file) => writeUnorganizedCloud(spec, dir, file, true),
  cloud_xyz: (spec, dir, file) => writeUnorganizedCloud(spec, dir, file, false),
  tf_depth: writeTfDepth,
  cut: writeCut,
  db3: writeDb3,
};

async function main() {
  const specPath = process.argv[2];
  if (!specPath) throw new Error("usage: node write_recordings.js SPEC.json");
  const spec = JSON.parse(fs.readFileSync(specPath, "utf8"));
  const dir = path.dirname(specPath);
  await zstd.isLoaded;
  for (const out of spec.outputs) {
    const writer = VARIANTS[out.variant];
    if (!writer) throw new Error(`unknown variant ${out.variant}`);
    await writer(spec, dir, path.resolve(dir, out.path));
  }
}

main().catch((e) => {
  console.error(e.stack || String(e));
  process.exit(1);
});
