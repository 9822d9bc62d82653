// Decode every message of an MCAP file the way Foxglove does (@mcap/core reads the indexed file,
// @foxglove/rosmsg parses each channel's ros2msg schema text, @foxglove/rosmsg2-serialization
// decodes the CDR) and print every field of every message, one JSON line per message:
//   {"topic", "schema", "log_time", "fields"}
// then a final {"summary"} line. Values are written so the Rust test compares them exactly:
// floats as the hex of their little-endian IEEE 754 double ({"$f64": "..."}; a float32 is
// widened exactly), integers as decimal strings ({"$int": "..."}; 64-bit integers arrive as
// BigInt), uint8 arrays as hex ({"$bytes": "..."}). The walk follows the parsed definitions,
// so a float that happens to be integral is still a float. Exit 1 on any failure.
import { McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";
import { open } from "node:fs/promises";

const path = process.argv[2];
if (path === undefined) {
  console.error("usage: fields.mjs FILE.mcap");
  process.exit(64);
}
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

const f64 = new DataView(new ArrayBuffer(8));
function floatHex(x) {
  f64.setFloat64(0, x, true);
  let s = "";
  for (let i = 0; i < 8; i++) s += f64.getUint8(i).toString(16).padStart(2, "0");
  return { $f64: s };
}
function bytesHex(a) {
  let s = "";
  for (const b of a) s += b.toString(16).padStart(2, "0");
  return { $bytes: s };
}
const INTS = new Set(["int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "byte", "char"]);
function primitive(type, v) {
  if (type === "float32" || type === "float64") return floatHex(v);
  if (INTS.has(type)) return { $int: v.toString() };
  if (type === "bool" || type === "string") return v;
  if (type === "time" || type === "duration") return { sec: { $int: v.sec.toString() }, nanosec: { $int: v.nanosec.toString() } };
  throw new Error(`unexpected primitive type ${type}`);
}
function convert(defs, fields, msg) {
  const out = {};
  for (const field of fields) {
    if (field.isConstant === true) continue;
    const v = msg[field.name];
    if (field.isComplex === true) {
      const nested = defs.get(field.type);
      out[field.name] = field.isArray === true ? Array.from(v, (x) => convert(defs, nested, x)) : convert(defs, nested, v);
    } else if (field.isArray === true) {
      out[field.name] = field.type === "uint8" || field.type === "byte" ? bytesHex(v) : Array.from(v, (x) => primitive(field.type, x));
    } else {
      out[field.name] = primitive(field.type, v);
    }
  }
  return out;
}

const channels = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (schema.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") throw new Error(`${ch.topic}: ${schema.encoding}/${ch.messageEncoding}`);
  const parsed = parse(new TextDecoder().decode(schema.data), { ros2: true });
  const root = parsed.find((d) => !(d.definitions.length > 0 && d.definitions.every((f) => f.isConstant)));
  const defs = new Map(parsed.map((d) => [d.name ?? "", d.definitions]));
  channels.set(id, { topic: ch.topic, schema: schema.name, reader: new MessageReader(parsed), defs, root: root.definitions });
}
let count = 0;
for await (const m of reader.readMessages()) {
  const c = channels.get(m.channelId);
  const msg = c.reader.readMessage(m.data);
  if (c.reader.lastReadHadTrailingBytes()) throw new Error(`${c.topic} at ${m.logTime}: trailing bytes after the message`);
  const fields = convert(c.defs, c.root, msg);
  console.log(JSON.stringify({ topic: c.topic, schema: c.schema, log_time: m.logTime.toString(), fields }));
  count++;
}
console.log(JSON.stringify({ summary: { messages: count, channels: channels.size } }));
await handle.close();
