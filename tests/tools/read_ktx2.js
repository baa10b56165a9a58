// Read a KTX2 file with the npm package ktx-parse (a reader nobody on this project wrote) and print what it sees.
const { readFileSync } = require("node:fs");
const { createHash } = require("node:crypto");
const { read } = require("ktx-parse");

const c = read(new Uint8Array(readFileSync(process.argv[2])));
const dfd = c.dataFormatDescriptor[0];
const text = {};
for (const [k, v] of Object.entries(c.keyValue)) {
  text[k] = typeof v === "string" ? v : new TextDecoder().decode(v).replace(/\0+$/, "");
}
console.log(JSON.stringify({
  vkFormat: c.vkFormat, typeSize: c.typeSize, pixelWidth: c.pixelWidth, pixelHeight: c.pixelHeight,
  levels: c.levels.map((l) => ({ bytes: l.levelData.byteLength,
                                 sha256: createHash("sha256").update(l.levelData).digest("hex") })),
  keyValue: text, colorModel: dfd.colorModel, transferFunction: dfd.transferFunction,
  texelBlockDimension: dfd.texelBlockDimension, bytesPlane: dfd.bytesPlane,
  samples: dfd.samples.map((s) => ({ bitOffset: s.bitOffset, bitLength: s.bitLength, channelType: s.channelType })),
}));
