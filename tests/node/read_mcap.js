// Reads an MCAP file with @mcap/core, as Foxglove and Lichtblick do, and prints what it holds as JSON, for
// discern's tests of the files it writes.
//
//   node read_mcap.js FILE.mcap
//
// The file is read twice: record by record with McapStreamReader (CRCs checked: every chunk, the data section,
// the summary), and through its summary with McapIndexedReader (chunk indexes and message indexes), which must
// agree. Messages of "protobuf" channels are decoded with protobufjs from the FileDescriptorSet in their schema
// (the way Foxglove decodes them); "cdr" and other encodings are only counted. Prints:
//   { "profile", "library", "schemas": [{ "id", "name", "encoding" }],
//     "channels": [{ "id", "topic", "messageEncoding", "schema", "count", "logTimesInOrder",
//                    "first": <first message as JSON, protobuf only>, "last": ... }],
//     "messageCount", "chunkCount", "statistics": { "messageCount", "channelCount", "chunkCount" } }
// and exits 1 with the reason on anything it cannot read.
"use strict";

const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const zstd = require("@foxglove/wasm-zstd");
const lz4js = require("lz4js");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");

const decompressHandlers = {
  zstd: (data, size) => zstd.decompress(data, Number(size)),
  lz4: (data, size) => {
    const out = Uint8Array.from(lz4js.decompress(data, Number(size)));
    if (out.length !== Number(size)) throw new Error(`lz4 chunk of ${out.length} bytes, ${size} declared`);
    return out;
  },
};

function fileReadable(path) {
  const fd = fs.openSync(path, "r");
  const size = BigInt(fs.fstatSync(fd).size);
  return {
    size: async () => size,
    read: async (offset, length) => {
      const buffer = Buffer.alloc(Number(length));
      fs.readSync(fd, buffer, 0, Number(length), Number(offset));
      return new Uint8Array(buffer.buffer, buffer.byteOffset, buffer.length);
    },
  };
}

// A protobufjs type for a schema: its data is a serialized FileDescriptorSet, its name the message's full name.
const types = new Map();
function protobufType(schema) {
  if (!types.has(schema.id)) {
    const set = descriptor.FileDescriptorSet.decode(schema.data);
    const root = protobuf.Root.fromDescriptor(set);
    types.set(schema.id, root.lookupType(schema.name));
  }
  return types.get(schema.id);
}

function toJson(type, data) {
  const message = type.decode(data);
  return type.toObject(message, { longs: String, enums: String, bytes: (b) => `<${b.length} bytes>`, defaults: true });
}

async function main() {
  const path = process.argv[2];
  await zstd.isLoaded;
  // Record by record, every CRC checked.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(fs.readFileSync(path));
  let streamed = 0;
  let header;
  for (let record; (record = stream.nextRecord()) !== undefined;) {
    if (record.type === "Message") streamed++;
    if (record.type === "Header") header = record;
  }
  if (!stream.done()) throw new Error(`the stream reader stops ${stream.bytesRemaining()} bytes before the end`);

  const reader = await McapIndexedReader.Initialize({ readable: fileReadable(path), decompressHandlers });
  const channels = new Map();
  for (const [id, c] of reader.channelsById) {
    const schema = reader.schemasById.get(c.schemaId);
    channels.set(id, {
      id, topic: c.topic, messageEncoding: c.messageEncoding, schema: schema ? schema.name : null, count: 0,
      logTimesInOrder: true, lastTime: -1n, first: null, last: null,
    });
  }
  let count = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const c = channels.get(m.channelId);
    if (!c) throw new Error(`message on channel ${m.channelId}, which the summary does not define`);
    if (m.logTime < c.lastTime) c.logTimesInOrder = false;
    c.lastTime = m.logTime;
    c.count++;
    count++;
    if (c.messageEncoding === "protobuf") {
      const schema = reader.schemasById.get(reader.channelsById.get(m.channelId).schemaId);
      const json = toJson(protobufType(schema), m.data);
      if (c.first === null) c.first = json;
      c.last = json;
    }
  }
  if (count !== streamed) throw new Error(`the indexed reader finds ${count} messages, the stream reader ${streamed}`);
  const out = {
    profile: header.profile,
    library: header.library,
    schemas: [...reader.schemasById.values()].map((s) => ({ id: s.id, name: s.name, encoding: s.encoding })),
    channels: [...channels.values()].map(({ lastTime, ...c }) => c),
    messageCount: count,
    chunkCount: reader.chunkIndexes.length,
    statistics: reader.statistics ? {
      messageCount: Number(reader.statistics.messageCount),
      channelCount: reader.statistics.channelCount,
      chunkCount: reader.statistics.chunkCount,
    } : null,
  };
  process.stdout.write(JSON.stringify(out));
}

main().catch((e) => {
  console.error(e.stack || String(e));
  process.exit(1);
});
