#!/usr/bin/env node
// A discern client written from proto/discern/v1/*.proto alone, with @grpc/grpc-js and @grpc/proto-loader
// loaded as docs/api.md ("Clients in other languages") says, against a discern-server it starts itself:
//   node client_from_proto.js SERVER_BINARY PROTO_DIR HEALTH_PROTO_DIR
// DISCERN_DATA_DIR (optional): real TUM frames for Analyze and a stream; without it those checks say they
// are skipped and the rest runs on frames built here. Exits 0 when every check passes, 1 on a failure, 77
// (skipped) when the npm packages are not installed.
'use strict';

const fs = require('fs');
const path = require('path');
const { spawn } = require('child_process');

let grpc, protoLoader;
try {
  grpc = require('@grpc/grpc-js');
  protoLoader = require('@grpc/proto-loader');
} catch (e) {
  console.log(`skipped: @grpc/grpc-js or @grpc/proto-loader missing (npm ci in tests/node): ${e.message}`);
  process.exit(77);
}

const [serverBinary, protoDir, healthDir] = process.argv.slice(2);
if (!serverBinary || !protoDir || !healthDir) {
  console.error('usage: client_from_proto.js SERVER_BINARY PROTO_DIR HEALTH_PROTO_DIR');
  process.exit(2);
}

let failures = 0;
function check(ok, what, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
  if (!ok) failures++;
  return ok;
}

// The options docs/api.md recommends.
const kLoadOptions = { keepCase: true, longs: String, enums: String, defaults: true, oneofs: true };
const discern = grpc.loadPackageDefinition(protoLoader.loadSync(
  ['discern/v1/discern_service.proto'], { ...kLoadOptions, includeDirs: [protoDir] })).discern.v1;
const health = grpc.loadPackageDefinition(protoLoader.loadSync(
  ['grpc/health/v1/health.proto'], { ...kLoadOptions, includeDirs: [healthDir] })).grpc.health.v1;

// Starts discern-server on a free port; resolves to [process, "127.0.0.1:PORT"].
function startServer() {
  return new Promise((resolve, reject) => {
    const proc = spawn(serverBinary, ['--port=0', '--model_store=:memory:', '--log_level=warning'],
                       { stdio: ['ignore', 'pipe', 'inherit'] });
    let out = '';
    const timer = setTimeout(() => { proc.kill('SIGKILL'); reject(new Error('no listening line in 60 s')); },
                             60000);
    proc.stdout.on('data', (chunk) => {
      out += chunk.toString();
      const m = out.match(/^discern-server listening on (127\.0\.0\.1:\d+)$/m);
      if (m) { clearTimeout(timer); resolve([proc, m[1]]); }
    });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited with ${code}`)); });
  });
}

function unary(client, method, request, deadlineS = 120) {
  return new Promise((resolve, reject) => {
    client[method](request, { deadline: Date.now() + deadlineS * 1000 },
                   (err, response) => (err ? reject(err) : resolve(response)));
  });
}

const kKinect = { width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, distortion: [] };

// A 640x480 frame built here: a grey table 1 m below the camera, tilted away, with a red box 12 cm above it,
// raw RGB8 + float32 depth in metres (2.1 MB).
function builtFrame(id) {
  const w = 640, h = 480;
  const rgb = Buffer.alloc(w * h * 3);
  const depth = Buffer.alloc(w * h * 4);
  let seed = 12345;
  const noise = () => { seed = (seed * 1103515245 + 12345) & 0x7fffffff; return (seed >> 16) % 24; };
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      const i = y * w + x;
      const box = x >= 260 && x < 380 && y >= 200 && y < 300;
      const z = (box ? 0.88 : 1.0) + 0.0008 * (240 - y);
      depth.writeFloatLE(z, 4 * i);
      rgb[3 * i] = box ? 200 + noise() : 120 + noise();
      rgb[3 * i + 1] = box ? 30 + noise() : 120 + noise();
      rgb[3 * i + 2] = box ? 30 + noise() : 110 + noise();
    }
  }
  return {
    frame_id: id,
    timestamp_ns: '1000',
    color: { raw: { width: w, height: h, stride_bytes: 0, format: 'PIXEL_FORMAT_RGB8', data: rgb } },
    color_intrinsics: kKinect,
    range: { raw_depth: { width: w, height: h, stride_bytes: 0, format: 'DEPTH_FORMAT_FLOAT32',
                          units_per_metre: 1, data: depth } },
    range_intrinsics: kKinect,
  };
}

// A TUM frame as the proto expects it: the PNG files' bytes, depth at 5000 per metre.
function tumFrame(dir, color, depth, id) {
  return {
    frame_id: id,
    timestamp_ns: '42',
    color: { encoded: { encoding: 'IMAGE_ENCODING_PNG', data: fs.readFileSync(path.join(dir, color)) } },
    color_intrinsics: kKinect,
    range: { depth_png: { png: fs.readFileSync(path.join(dir, depth)), units_per_metre: 5000 } },
    range_intrinsics: kKinect,
  };
}

function sumCounts(mask) { return mask.counts.reduce((a, b) => a + Number(b), 0); }

// Streams `frames`, options in the first message, writing each frame once the previous write has completed;
// resolves to { results, ahead } where ahead[i] = frames written - results read when write i completed.
function stream(client, frames, options) {
  return new Promise((resolve, reject) => {
    const call = client.StreamAnalyze({ deadline: Date.now() + 240000 });
    const results = [];
    const ahead = [];
    call.on('data', (response) => results.push(response.result));
    call.on('error', reject);
    call.on('end', () => resolve({ results, ahead }));
    (async () => {
      for (let i = 0; i < frames.length; ++i) {
        const request = { frame: frames[i] };
        if (i === 0) request.options = options;
        await new Promise((res, rej) => call.write(request, (err) => (err ? rej(err) : res())));
        ahead.push(i + 1 - results.length);
      }
      call.end();
    })().catch(reject);
  });
}

async function main() {
  const [proc, address] = await startServer();
  const channelOptions = { 'grpc.max_receive_message_length': 16 * 1024 * 1024 };
  const client = new discern.Discern(address, grpc.credentials.createInsecure(), channelOptions);
  const healthClient = new health.Health(address, grpc.credentials.createInsecure());
  try {
    for (const service of ['', 'discern.v1.Discern']) {
      const r = await unary(healthClient, 'Check', { service });
      check(r.status === 'SERVING', `health of "${service}" is SERVING`, r.status);
    }

    const info = await unary(client, 'GetServerInfo', {});
    check(info.version.length > 0, 'GetServerInfo: version', info.version);
    check(info.pipelines.includes('PIPELINE_STRUCTURE_DISCOVERY'), 'GetServerInfo: pipelines by name',
          info.pipelines.join(' '));
    check(info.limits.max_receive_message_bytes === String(16 << 20),
          'GetServerInfo: uint64 limits arrive as strings', info.limits.max_receive_message_bytes);
    check(info.limits.stream_window_bytes === '65535', 'GetServerInfo: the stream window behind LOSSLESS',
          info.limits.stream_window_bytes);
    check(info.parameters.some((p) => p.name === 'tabletop.min_cluster_pixels'),
          'GetServerInfo: parameter names');
    check(info.model_store_revision === '0', 'GetServerInfo: int64 store revision as a string',
          info.model_store_revision);

    // Analyze: a real frame when the data are there, else the built one.
    const dataDir = process.env.DISCERN_DATA_DIR;
    const tumDir = dataDir ? path.join(dataDir, 'tum') : '';
    const haveTum = tumDir !== '' && fs.existsSync(path.join(tumDir, 'TUM_color.png'));
    if (!haveTum) console.log('skip: DISCERN_DATA_DIR/tum not found; Analyze and the stream use built frames');
    const frame = haveTum ? tumFrame(tumDir, 'TUM_color.png', 'TUM_depth.png', 'tum-office') : builtFrame('built');
    const analyzed = await unary(client, 'Analyze', {
      frame,
      options: { include_label_image: { value: true }, top_n: 8 },
    });
    const result = analyzed.result;
    check(result.frame_id === frame.frame_id, 'Analyze: frame_id echoed', result.frame_id);
    check(result.timestamp_ns === frame.timestamp_ns, 'Analyze: int64 timestamp_ns echoed as a string',
          result.timestamp_ns);
    check(result.image_width === 640 && result.image_height === 480, 'Analyze: image size',
          `${result.image_width}x${result.image_height}`);
    check(result.structures.length >= 2 && result.structures.length <= 8,
          'Analyze: structures (top_n 8)', String(result.structures.length));
    check(result.structures.every((s, i) => s.rank === i && s.pipeline === 'PIPELINE_STRUCTURE_DISCOVERY'),
          'Analyze: ranks 0.. in order, pipeline enum by name');
    check(result.structures.every((s) => s.mask && sumCounts(s.mask) === 640 * 480 &&
                                         s.pixel_count > 0 && s.point_count > 0),
          'Analyze: every mask is COCO RLE over the whole image, with pixels and points');
    check(result.structures.every((s) => s.box.x_min <= s.box.x_max && s.box.y_max < 480),
          'Analyze: inclusive boxes inside the image');
    check(Buffer.isBuffer(result.label_image_png) &&
          result.label_image_png.subarray(1, 4).toString() === 'PNG', 'Analyze: label image as PNG bytes');
    check(result.structures.every((s) => Object.values(s.features).every((v) => typeof v === 'number')) &&
          result.structures.some((s) => typeof s.features.appearance === 'number') &&
          typeof result.structures[0].features.role_above === 'number',
          'Analyze: features as a plain object of numbers by name');

    // StreamAnalyze of a few frames.
    const frames = haveTum
      ? [tumFrame(tumDir, '1.png', '1_depth.png', 'tum-1'), tumFrame(tumDir, '2.png', '2_depth.png', 'tum-2'),
         tumFrame(tumDir, 'TUM_color.png', 'TUM_depth.png', 'tum-office')]
      : [builtFrame('b0'), builtFrame('b1'), builtFrame('b2')];
    const few = await stream(client, frames, { pipelines: ['PIPELINE_TABLETOP'], top_n: 3 });
    check(few.results.length === frames.length, 'StreamAnalyze: one result per frame', String(few.results.length));
    check(few.results.every((r, i) => r.frame_id === frames[i].frame_id && !r.error),
          'StreamAnalyze: results in frame order, none an error',
          few.results.map((r) => r.frame_id + (r.error ? `(${r.error.message})` : '')).join(' '));
    check(few.results.every((r) => r.structures.length <= 3 &&
                                   r.structures.every((s) => s.pipeline === 'PIPELINE_TABLETOP')),
          'StreamAnalyze: the first message\'s options hold');

    // LOSSLESS back-pressure for this client: with max_queued_frames 1 and 2.1 MB frames written as fast as
    // write() completes, the sender stays within the queue + the frame analysed + the frame being received.
    const big = [];
    for (let i = 0; i < 10; ++i) big.push(builtFrame(`bp${i}`));
    const held = await stream(client, big, { max_queued_frames: 1 });
    const maxAhead = Math.max(...held.ahead);
    check(held.results.length === big.length && held.results.every((r) => !r.error),
          'StreamAnalyze LOSSLESS: every frame analysed');
    check(maxAhead <= 3 && maxAhead >= 2, 'StreamAnalyze LOSSLESS: frames written ahead of results <= 1 + 2',
          `${held.ahead.join(' ')} (max ${maxAhead})`);

    // RegisterObject + GetObject: a textured 200x160 image built here.
    const w = 200, h = 160, texture = Buffer.alloc(w * h * 3);
    let s = 7;
    for (let i = 0; i < texture.length; i += 3) {
      const x = (i / 3) % w, y = Math.floor(i / 3 / w);
      s = (s * 1103515245 + 12345) & 0x7fffffff;
      const v = ((x >> 3) + (y >> 3)) % 2 ? 220 : 30;
      texture[i] = texture[i + 1] = texture[i + 2] = (v + (s >> 20) % 30) & 0xff;
    }
    const registered = await unary(client, 'RegisterObject', {
      label: 'node-checker',
      images: [{ image: { raw: { width: w, height: h, format: 'PIXEL_FORMAT_RGB8', data: texture } } }],
    });
    const model = registered.model;
    check(/^[1-9][0-9]*$/.test(model.model_id), 'RegisterObject: int64 model_id as a string', model.model_id);
    check(model.keypoint_count > 0 && model.view_count === 1, 'RegisterObject: keypoints of one view',
          `${model.keypoint_count} keypoints`);
    const fetched = (await unary(client, 'GetObject', { model_id: model.model_id })).model;
    check(fetched.created_unix_ms === model.created_unix_ms && Number(model.created_unix_ms) > 1.5e12,
          'GetObject: created_unix_ms equal to RegisterObject\'s', `${fetched.created_unix_ms}`);
    check(fetched.label === 'node-checker' && fetched.views.length === 1 && fetched.views[0].width === w,
          'GetObject: label and view');

    // An invalid request: INVALID_ARGUMENT naming the field path.
    const bad = builtFrame('bad');
    bad.color_intrinsics = { ...kKinect, fx: 0 };
    try {
      await unary(client, 'Analyze', { frame: bad });
      check(false, 'Analyze with fx = 0 is refused');
    } catch (err) {
      check(err.code === grpc.status.INVALID_ARGUMENT && err.details.includes('frame.color_intrinsics.fx'),
            'Analyze with fx = 0: INVALID_ARGUMENT naming frame.color_intrinsics.fx',
            `${err.code} ${err.details}`);
    }
  } finally {
    client.close();
    healthClient.close();
    proc.kill('SIGTERM');
  }
  console.log(failures === 0 ? 'all checks passed' : `${failures} check(s) failed`);
  process.exit(failures === 0 ? 0 : 1);
}

main().catch((err) => {
  console.error(`FAIL ${err.stack || err}`);
  process.exit(1);
});
