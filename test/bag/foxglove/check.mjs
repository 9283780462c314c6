// Reads MCAP bags with the libraries Foxglove uses for ROS 2 MCAP files: @mcap/core's indexed
// reader (summary, chunk indexes, CRCs), @mcap/support's zstd/lz4 handlers, @foxglove/rosmsg
// (ros2msg schema parsing) and @foxglove/rosmsg2-serialization (CDR). Decodes every message
// and prints one JSON line per bag: {bag, topics: {topic: [schema, count]}, first pose}.
// Usage: node check.mjs BAG...   (exit 1 on any error)
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const decompressHandlers = await loadDecompressHandlers();
for (const path of process.argv.slice(2)) {
  const file = await open(path, "r");
  const readable = {
    size: async () => BigInt((await file.stat()).size),
    read: async (offset, size) => {
      const buf = new Uint8Array(Number(size));
      await file.read(buf, 0, Number(size), Number(offset));
      return buf;
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  if (reader.header.profile !== "ros2") throw new Error(`${path}: profile ${reader.header.profile}`);
  const decoders = new Map();
  const topics = {};
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    if (schema.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") {
      throw new Error(`${path}: ${ch.topic} is ${schema.encoding}/${ch.messageEncoding}`);
    }
    const text = new TextDecoder().decode(schema.data);
    decoders.set(id, new MessageReader(parse(text, { ros2: true })));
    topics[ch.topic] = [schema.name, 0];
  }
  let firstPose = null;
  for await (const msg of reader.readMessages({ validateCrcs: true })) {
    const ch = reader.channelsById.get(msg.channelId);
    const value = decoders.get(msg.channelId).readMessage(msg.data);
    topics[ch.topic][1] += 1;
    if (ch.topic === "/rpr/platform_pose" && firstPose === null) firstPose = value.pose.position;
  }
  await file.close();
  console.log(JSON.stringify({ bag: path, topics, firstPose }));
}
