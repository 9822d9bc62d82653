// Decode every message of an MCAP file the way Foxglove does: @mcap/core reads the file
// (indexed, zstd chunks via fzstd), @foxglove/rosmsg parses each channel's ros2msg schema
// text, @foxglove/rosmsg2-serialization decodes the CDR. Prints one JSON line per message:
// {"topic", "schema", "keys"} and a final {"summary"} line. Exit 1 on any failure.
import { McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";
import { open } from "node:fs/promises";

const path = process.argv[2];
const handle = await open(path, "r");
const size = (await handle.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
if (reader.header.profile !== "ros2") throw new Error(`profile ${reader.header.profile}`);
const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (schema.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") throw new Error(`${ch.topic}: ${schema.encoding}/${ch.messageEncoding}`);
  const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
  readers.set(id, { topic: ch.topic, schema: schema.name, reader: new MessageReader(defs) });
}
let count = 0;
for await (const m of reader.readMessages()) {
  const r = readers.get(m.channelId);
  const msg = r.reader.readMessage(m.data);
  const keys = Object.keys(msg).sort();
  let extra = {};
  if (r.schema === "graspcue_msgs/msg/GraspRanking") {
    extra = { candidates: msg.candidates.length, first_cost_h: msg.candidates[0]?.cost_h ?? null, raw: Number(msg.raw_candidate_count) };
  }
  if (r.schema === "sensor_msgs/msg/PointCloud2") {
    extra = { width: msg.width, point_step: msg.point_step, fields: msg.fields.map((f) => f.name) };
  }
  console.log(JSON.stringify({ topic: r.topic, schema: r.schema, keys, ...extra }));
  count++;
}
console.log(JSON.stringify({ summary: { messages: count, channels: readers.size } }));
await handle.close();
