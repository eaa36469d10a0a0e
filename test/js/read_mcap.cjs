// Read an MCAP file with @mcap/core, the reader library of Foxglove, and print what it sees as
// JSON: header, channels (topic, encodings, schema, metadata), per-topic message counts and
// first/last log times, metadata record names, and each topic's first message decoded the way
// Foxglove decodes ROS 2 data (@foxglove/rosmsg parses the schema text, rosmsg2-serialization
// reads the CDR). Messages are read with CRC validation.
// Usage: node read_mcap.cjs FILE.mcap   (NODE_PATH must reach the node_modules of test.sh)
'use strict';
const fs = require('fs');
const { McapIndexedReader } = require('@mcap/core');
const fzstd = require('fzstd');
const { parse } = require('@foxglove/rosmsg');
const { MessageReader } = require('@foxglove/rosmsg2-serialization');

// JSON with bigints and typed arrays as plain numbers and arrays
function plain(value) {
  return JSON.parse(JSON.stringify(value, (k, v) => {
    if (typeof v === 'bigint') return Number(v);
    if (ArrayBuffer.isView(v)) return Array.from(v);
    return v;
  }));
}

async function main(path) {
  const fd = fs.openSync(path, 'r');
  const readable = {
    size: async () => BigInt(fs.fstatSync(fd).size),
    read: async (offset, size) => {
      const buf = Buffer.alloc(Number(size));
      fs.readSync(fd, buf, 0, Number(size), Number(offset));
      return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
    },
  };
  const reader = await McapIndexedReader.Initialize({
    readable,
    decompressHandlers: { zstd: (data, size) => fzstd.decompress(data, new Uint8Array(Number(size))) },
  });
  const channels = [];
  const decoders = new Map();
  for (const ch of reader.channelsById.values()) {
    const schema = reader.schemasById.get(ch.schemaId);
    channels.push({
      topic: ch.topic,
      messageEncoding: ch.messageEncoding,
      schemaName: schema ? schema.name : null,
      schemaEncoding: schema ? schema.encoding : null,
      schemaText: schema ? new TextDecoder().decode(schema.data) : null,
      metadata: Object.fromEntries(ch.metadata),
    });
    if (schema && schema.encoding === 'ros2msg') {
      const text = new TextDecoder().decode(schema.data);
      decoders.set(ch.id, new MessageReader(parse(text, { ros2: true })));
    }
  }
  const counts = {};
  const first = {};
  const last = {};
  const decoded = {};
  for await (const msg of reader.readMessages({ validateCrcs: true })) {
    const topic = reader.channelsById.get(msg.channelId).topic;
    counts[topic] = (counts[topic] || 0) + 1;
    if (!(topic in first)) {
      first[topic] = msg.logTime.toString();
      decoded[topic] = plain(decoders.get(msg.channelId).readMessage(msg.data));
    }
    last[topic] = msg.logTime.toString();
  }
  const metadata = [];
  for await (const m of reader.readMetadata()) metadata.push(m.name);
  console.log(JSON.stringify({
    profile: reader.header.profile,
    library: reader.header.library,
    chunks: reader.chunkIndexes.length,
    compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))],
    channels, counts, first, last, metadata, decoded,
  }));
}

main(process.argv[2]).catch((err) => { console.error(String(err)); process.exit(1); });
