// Writes proto/foxglove/*.proto, the Foxglove message schemas discern's MCAP output uses (RawImage,
// CompressedImage, CameraCalibration, ImageAnnotations, SceneUpdate and what they import), from the npm package
// @foxglove/schemas (MIT, Foxglove Technologies Inc; its notice is proto/foxglove/LICENSE). The generated files
// are committed; run this again only to move to another version of the package:
//
//   NODE_PATH=tests/node/node_modules node scripts/generate_foxglove_protos.js
"use strict";

const fs = require("fs");
const path = require("path");
const schemas = require("@foxglove/schemas/internal");
const version = require("@foxglove/schemas/package.json").version;

const ROOTS = ["RawImage", "CompressedImage", "CameraCalibration", "ImageAnnotations", "SceneUpdate"];
const out = path.join(__dirname, "..", "proto", "foxglove");
const enums = Object.values(schemas.foxgloveEnumSchemas);

const done = new Set();
const queue = [...ROOTS];
while (queue.length > 0) {
  const name = queue.shift();
  if (done.has(name)) continue;
  done.add(name);
  const schema = schemas.foxgloveMessageSchemas[name];
  if (!schema) throw new Error(`no Foxglove schema ${name}`);
  const text = schemas.generateProto(schema, enums.filter((e) => e.parentSchemaName === schema.name));
  for (const m of text.matchAll(/import "foxglove\/(\w+)\.proto";/g)) queue.push(m[1]);
  const notice = `// From @foxglove/schemas ${version} (MIT License, Copyright (c) Foxglove Technologies Inc; see LICENSE\n` +
    "// in this folder), written by scripts/generate_foxglove_protos.js.\n";
  fs.writeFileSync(path.join(out, `${name}.proto`), notice + text);
}
console.log([...done].sort().join(" "));
