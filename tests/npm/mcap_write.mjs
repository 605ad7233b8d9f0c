// Writes an MCAP file as a user's rosbag2 recording looks, with @mcap/core's
// writer and @foxglove/rosmsg2-serialization's CDR encoder, for
// `corral dataset import` to read: robots 1, 2 and 3 on
// /robot<ID>/image_raw (sensor_msgs/msg/Image in rgb8, mono8 and bgr8,
// WIDTH x HEIGHT, FRAMES frames each), robot 4 on
// /robot<ID>/image_raw/compressed with the PNG files given, ground truth on
// /groundtruth/object, and a /rosout topic the import ignores. Pixel (x, y)
// of channel c in frame k of robot r is (3x + 5y + 7k + 11c + 13r) mod 256,
// channels in the encoding's order. Frame k of robot r is stamped
// k * 0.1 s + r ms.
// Usage: node mcap_write.mjs OUT.mcap WIDTH HEIGHT FRAMES PNG...
import { McapWriter } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageWriter } from "@foxglove/rosmsg2-serialization";
import { open, readFile } from "node:fs/promises";

const [out, w, h, n, ...pngs] = process.argv.slice(2);
const width = Number(w), height = Number(h), frames = Number(n);
const sep = "=".repeat(80) + "\n";
const header =
  sep + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" +
  sep + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const defs = {
  "sensor_msgs/msg/Image":
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n" +
    "uint32 step\nuint8[] data\n" + header,
  "sensor_msgs/msg/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n" + header,
  "geometry_msgs/msg/PoseStamped":
    "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + header +
    sep + "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n" +
    sep + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" +
    sep + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
  "rcl_interfaces/msg/Log": "uint8 level\nstring msg\n",
};

const handle = await open(out, "w");
let position = 0n;
const writable = {
  position: () => position,
  write: async (buffer) => {
    await handle.write(buffer);
    position += BigInt(buffer.byteLength);
  },
};
const writer = new McapWriter({ writable, chunkSize: 64 * 1024 });
await writer.start({ profile: "ros2", library: "mcap_write.mjs" });
const schemas = {}, encoders = {};
for (const [name, text] of Object.entries(defs)) {
  schemas[name] = await writer.registerSchema({
    name, encoding: "ros2msg", data: new TextEncoder().encode(text),
  });
  encoders[name] = new MessageWriter(parse(text, { ros2: true }));
}
const channel = (topic, type) =>
  writer.registerChannel({ topic, schemaId: schemas[type], messageEncoding: "cdr", metadata: new Map() });
const channels = {
  1: await channel("/robot1/image_raw", "sensor_msgs/msg/Image"),
  2: await channel("/robot2/image_raw", "sensor_msgs/msg/Image"),
  3: await channel("/robot3/image_raw", "sensor_msgs/msg/Image"),
  4: await channel("/robot4/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
};
const truth = await channel("/groundtruth/object", "geometry_msgs/msg/PoseStamped");
const rosout = await channel("/rosout", "rcl_interfaces/msg/Log");
const encodings = { 1: ["rgb8", 3], 2: ["mono8", 1], 3: ["bgr8", 3] };
const seq = {};
async function add(ch, type, t, msg) {
  seq[ch] = (seq[ch] ?? 0) + 1;
  await writer.addMessage({
    channelId: ch, sequence: seq[ch], logTime: t, publishTime: t,
    data: encoders[type].writeMessage(msg),
  });
}
const stampOf = (t) => ({ sec: Number(t / 1000000000n), nanosec: Number(t % 1000000000n) });
for (let k = 0; k < frames; ++k) {
  for (const r of [1, 2, 3, 4]) {
    const t = BigInt(k) * 100000000n + BigInt(r) * 1000000n;
    const hdr = { stamp: stampOf(t), frame_id: `robot${r}/cam0` };
    if (r === 4) {
      if (k >= pngs.length) continue;
      const data = new Uint8Array(await readFile(pngs[k]));
      await add(channels[r], "sensor_msgs/msg/CompressedImage", t, { header: hdr, format: "png", data });
      continue;
    }
    const [encoding, c] = encodings[r];
    // Rows padded by 2 bytes, as drivers with aligned rows send them.
    const step = width * c + 2;
    const data = new Uint8Array(step * height);
    for (let y = 0; y < height; ++y)
      for (let x = 0; x < width; ++x)
        for (let ch = 0; ch < c; ++ch)
          data[y * step + x * c + ch] = (3 * x + 5 * y + 7 * k + 11 * ch + 13 * r) % 256;
    await add(channels[r], "sensor_msgs/msg/Image", t, {
      header: hdr, height, width, encoding, is_bigendian: 0, step, data,
    });
  }
  const t = BigInt(k) * 100000000n;
  const yaw = 0.1 * k;
  await add(truth, "geometry_msgs/msg/PoseStamped", t, {
    header: { stamp: stampOf(t), frame_id: "world" },
    pose: { position: { x: 0.01 * k, y: -0.02 * k, z: 0 },
            orientation: { x: 0, y: 0, z: Math.sin(yaw / 2), w: Math.cos(yaw / 2) } },
  });
  await add(rosout, "rcl_interfaces/msg/Log", t, { level: 20, msg: `frame ${k}` });
}
await writer.end();
await handle.close();
