// Reads an MCAP file that `corral dataset export` wrote with @mcap/core (its
// indexed reader and its stream reader, both checking CRCs), decodes every
// message with @foxglove/rosmsg2-serialization from the file's own ros2msg
// schemas, and compares each with the dataset it came from: every image's
// bytes with the PNG file, every CameraInfo's size with sensor.yaml, every
// pose with groundtruth.csv. Usage: node mcap_check.mjs FILE.mcap DATASET.
// Prints one JSON line of counts; exit status 1 with the first mismatch.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { open, readFile, readdir } from "node:fs/promises";
import path from "node:path";

const [file, dataset] = process.argv.slice(2);
function fail(why) {
  console.error(`${file}: ${why}`);
  process.exit(1);
}
function expect(ok, why) {
  if (!ok) fail(why);
}

const handle = await open(file, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const b = new Uint8Array(Number(size));
    await handle.read(b, 0, Number(size), Number(offset));
    return b;
  },
};
const reader = await McapIndexedReader.Initialize({ readable });
expect(reader.header.profile === "ros2", `profile '${reader.header.profile}'`);

// The dataset's robots, sensors and ground truth.
const robots = (await readdir(dataset)).filter((d) => /^robot\d+$/.test(d)).sort();
const sizes = new Map();
const frames = new Map();
for (const r of robots) {
  const cam = path.join(dataset, r, "mav0", "cam0");
  const sensor = await readFile(path.join(cam, "sensor.yaml"), "utf8");
  const m = /resolution:\s*\[(\d+),\s*(\d+)\]/.exec(sensor);
  sizes.set(r, [Number(m[1]), Number(m[2])]);
  const csv = (await readFile(path.join(cam, "data.csv"), "utf8")).trim().split("\n").slice(1);
  frames.set(r, new Map(csv.map((l) => l.split(",")).map(([t, f]) => [t, path.join(cam, "data", f)])));
}
const truth = new Map();
try {
  const csv = (await readFile(path.join(dataset, "groundtruth.csv"), "utf8")).trim().split("\n");
  for (const l of csv.slice(1)) {
    const [t, entity, x, y, theta] = l.split(",");
    truth.set(`${entity}@${t}`, [Number(x), Number(y), Number(theta)]);
  }
} catch {}

const expectedTopics = new Set();
for (const r of robots) {
  expectedTopics.add(`/${r}/image_raw/compressed`);
  expectedTopics.add(`/${r}/camera_info`);
}
for (const key of truth.keys()) expectedTopics.add(`/groundtruth/${key.split("@")[0]}`);
const topics = new Set([...reader.channelsById.values()].map((c) => c.topic));
expect(
  [...expectedTopics].every((t) => topics.has(t)) && topics.size === expectedTopics.size,
  `topics ${[...topics].sort()} are not ${[...expectedTopics].sort()}`,
);

const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  expect(ch.messageEncoding === "cdr", `${ch.topic}: message encoding ${ch.messageEncoding}`);
  const schema = reader.schemasById.get(ch.schemaId);
  expect(schema && schema.encoding === "ros2msg", `${ch.topic}: schema encoding`);
  const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
  readers.set(id, { topic: ch.topic, type: schema.name, reader: new MessageReader(defs) });
}

const stats = reader.statistics;
expect(stats !== undefined, "no statistics in the summary");
expect(reader.chunkIndexes.length === stats.chunkCount && stats.chunkCount > 0, "chunk indexes");
for (const ci of reader.chunkIndexes) {
  expect(ci.messageIndexOffsets.size > 0, `chunk at ${ci.chunkStartOffset}: no message index`);
}
const attachments = new Map();
for await (const a of reader.readAttachments()) attachments.set(a.name, a.data);
expect(attachments.has("corral/team.yaml"), "no corral/team.yaml attachment");
const team = await readFile(path.join(dataset, "team.yaml"));
expect(Buffer.from(attachments.get("corral/team.yaml")).equals(team), "team.yaml differs");
for (const r of robots) expect(attachments.has(`corral/${r}/sensor.yaml`), `no ${r} sensor`);

const perChannel = new Map();
let count = 0, images = 0, poses = 0, infos = 0;
let last = -1n;
for await (const m of reader.readMessages()) {
  ++count;
  expect(m.logTime >= last, `message ${count}: log times not in order`);
  last = m.logTime;
  perChannel.set(m.channelId, (perChannel.get(m.channelId) ?? 0n) + 1n);
  const { topic, type, reader: decode } = readers.get(m.channelId);
  const msg = decode.readMessage(m.data);
  const stamp = BigInt(msg.header.stamp.sec) * 1000000000n + BigInt(msg.header.stamp.nanosec);
  expect(stamp === m.logTime, `${topic}: header stamp ${stamp} is not the log time ${m.logTime}`);
  const robot = topic.split("/")[1];
  if (type === "sensor_msgs/msg/CompressedImage") {
    expect(msg.format === "png", `${topic}: format ${msg.format}`);
    const png = await readFile(frames.get(robot).get(String(stamp)));
    expect(Buffer.from(msg.data).equals(png), `${topic} at ${stamp}: the bytes differ from the PNG`);
    ++images;
  } else if (type === "sensor_msgs/msg/CameraInfo") {
    const [w, h] = sizes.get(robot);
    expect(msg.width === w && msg.height === h, `${topic} at ${stamp}: ${msg.width}x${msg.height}`);
    ++infos;
  } else if (type === "geometry_msgs/msg/PoseStamped") {
    expect(msg.header.frame_id === "world", `${topic}: frame_id ${msg.header.frame_id}`);
    const want = truth.get(`${topic.split("/")[2]}@${stamp}`);
    expect(want !== undefined, `${topic} at ${stamp}: not in groundtruth.csv`);
    const q = msg.pose.orientation;
    const dyaw = Math.atan2(
      Math.sin(2 * Math.atan2(q.z, q.w) - want[2]),
      Math.cos(2 * Math.atan2(q.z, q.w) - want[2]),
    );
    expect(
      Math.abs(msg.pose.position.x - want[0]) < 1e-12 &&
        Math.abs(msg.pose.position.y - want[1]) < 1e-12 && Math.abs(dyaw) < 1e-12,
      `${topic} at ${stamp}: pose differs from groundtruth.csv`,
    );
    ++poses;
  } else {
    fail(`${topic}: unexpected type ${type}`);
  }
}
expect(BigInt(count) === stats.messageCount, `${count} messages, statistics say ${stats.messageCount}`);
for (const [id, n] of stats.channelMessageCounts) {
  expect(perChannel.get(id) === n, `channel ${id}: ${perChannel.get(id)} messages, statistics ${n}`);
}
let frameCount = 0;
for (const f of frames.values()) frameCount += f.size;
expect(images === frameCount, `${images} images, the dataset has ${frameCount} frames`);
expect(poses === truth.size, `${poses} poses, groundtruth.csv has ${truth.size}`);

// Seeking: a time window in the middle gives exactly the messages in it.
const mid = (stats.messageStartTime + stats.messageEndTime) / 2n;
const span = (stats.messageEndTime - stats.messageStartTime) / 10n;
let inWindow = 0;
for await (const m of reader.readMessages({ startTime: mid, endTime: mid + span })) {
  expect(m.logTime >= mid && m.logTime <= mid + span, "a seek returned a message outside it");
  ++inWindow;
}
let expectedInWindow = 0;
for await (const m of reader.readMessages()) {
  if (m.logTime >= mid && m.logTime <= mid + span) ++expectedInWindow;
}
expect(inWindow === expectedInWindow && inWindow > 0, `seek: ${inWindow} of ${expectedInWindow}`);

// The stream reader: every record in order, CRCs checked.
const stream = new McapStreamReader({ validateCrcs: true });
stream.append(await readFile(file));
let streamed = 0, records = 0, footer = false;
for (let r; (r = stream.nextRecord()); ) {
  ++records;
  if (r.type === "Message") ++streamed;
  if (r.type === "Footer") footer = true;
}
expect(stream.done() && footer, "the stream reader did not reach the footer");
expect(streamed === count, `stream reader: ${streamed} messages of ${count}`);

console.log(JSON.stringify({
  messages: count, images, camera_infos: infos, poses, chunks: reader.chunkIndexes.length,
  attachments: attachments.size, records, seek_window: inWindow,
}));
await handle.close();
