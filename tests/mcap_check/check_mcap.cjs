// The independent side of test_mcap (docs/INTEROP.md, "Verified against"): Foxglove's own MCAP
// and ROS 2 message libraries read the bags ugvreg writes, and write a bag that ugvreg imports.
//
//   node check_mcap.cjs MODULES check BAG [TOPIC=COUNT ...]
//       @mcap/core's McapStreamReader (validateCrcs: every chunk and attachment CRC) reads every
//       record; the data section CRC is recomputed; McapIndexedReader.Initialize reads the summary
//       (summary CRC, chunk indexes, statistics) and readMessages() must give exactly the streamed
//       messages; every schema is parsed by @foxglove/rosmsg (ros2) and every message decoded by
//       @foxglove/rosmsg2-serialization, consuming all its bytes, with per-type sanity checks;
//       each TOPIC must have COUNT messages. Then a flipped byte in the first chunk and one in the
//       summary must each make the readers fail.
//   node check_mcap.cjs MODULES write BAG EXPECTED.json
//       a ROS 2 bag as a driver stack records it (PointCloud2 with padded fields, Odometry,
//       tf_static), written by @mcap/core's McapWriter and rosmsg2-serialization's MessageWriter;
//       EXPECTED.json lists the points and poses ugvreg import-mcap must produce.
//   node check_mcap.cjs MODULES check-import DATASET EXPECTED.json
//       the imported dataset's frames.csv, slam.txt and binary PCDs hold exactly those.
// MODULES is the folder where `npm ci` installed package.json (scripts/setup.sh: BUILD/mcap-node).
"use strict";
const fs = require("fs");
const path = require("path");
const { createRequire } = require("module");

const [modules, mode, ...args] = process.argv.slice(2);
const req = createRequire(path.join(path.resolve(modules), "package.json"));
const { McapStreamReader, McapIndexedReader, McapWriter, TempBuffer } = req("@mcap/core");
const { FileHandleReadable } = req("@mcap/nodejs");
const { loadDecompressHandlers } = req("@mcap/support");
const { parse } = req("@foxglove/rosmsg");
const { MessageReader, MessageWriter } = req("@foxglove/rosmsg2-serialization");
const { crc32 } = req("@foxglove/crc");

function fail(message) {
  console.error(`check_mcap: FAIL: ${message}`);
  process.exit(1);
}
function expect(condition, message) {
  if (!condition) fail(message);
}

function streamRecords(bytes, decompressHandlers) {
  const reader = new McapStreamReader({ validateCrcs: true, decompressHandlers, includeChunks: true });
  reader.append(bytes);
  const records = [];
  for (let r; (r = reader.nextRecord()); ) records.push(r);
  if (!reader.done()) throw new Error("the stream ended before the footer and trailing magic");
  return records;
}

// Per-type checks of a decoded message beyond "it decodes".
function sane(type, m, where) {
  switch (type) {
    case "sensor_msgs/msg/PointCloud2": {
      expect(m.data.length === m.row_step * m.height, `${where}: data ${m.data.length} != row_step x height`);
      expect(m.point_step * m.width <= m.row_step, `${where}: point_step x width > row_step`);
      const names = m.fields.map((f) => f.name);
      for (const n of ["x", "y", "z"]) expect(names.includes(n), `${where}: no field ${n}`);
      for (const f of m.fields) expect(f.offset + 4 <= m.point_step, `${where}: field ${f.name} outside the point`);
      expect(m.width * m.height > 0, `${where}: an empty cloud`);
      break;
    }
    case "sensor_msgs/msg/Image":
      expect(m.step * m.height === m.data.length, `${where}: step x height != data length`);
      break;
    case "sensor_msgs/msg/CompressedImage":
      expect(m.format === "png" && m.data[0] === 0x89 && m.data[1] === 0x50, `${where}: not a PNG`);
      break;
    case "sensor_msgs/msg/CameraInfo":
      expect(m.k[0] > 0 && m.k[4] > 0 && m.k[8] === 1 && m.width > 0, `${where}: implausible intrinsics`);
      break;
    case "tf2_msgs/msg/TFMessage":
      for (const t of m.transforms) {
        const q = t.transform.rotation;
        expect(Math.abs(Math.hypot(q.x, q.y, q.z, q.w) - 1) < 1e-3, `${where}: rotation not a unit quaternion`);
        expect(t.header.frame_id.length > 0 && t.child_frame_id.length > 0, `${where}: unnamed frames`);
      }
      break;
    case "nav_msgs/msg/Odometry":
      expect(m.header.frame_id === "odom" && m.child_frame_id === "base_link", `${where}: frames ${m.header.frame_id} -> ${m.child_frame_id}`);
      break;
    case "sensor_msgs/msg/NavSatFix":
      expect(Math.abs(m.latitude) <= 90 && Math.abs(m.longitude) <= 180, `${where}: latitude/longitude out of range`);
      break;
    case "geometry_msgs/msg/PoseWithCovarianceStamped":
      for (let i = 0; i < 6; ++i)
        for (let j = 0; j < 6; ++j) expect(m.pose.covariance[6 * i + j] === m.pose.covariance[6 * j + i], `${where}: asymmetric covariance`);
      break;
    default:
      break;
  }
}

async function check(bagPath, expectations) {
  const bytes = new Uint8Array(fs.readFileSync(bagPath));
  const decompressHandlers = await loadDecompressHandlers();
  const records = streamRecords(bytes, decompressHandlers);
  expect(records[0].type === "Header" && records[0].profile === "ros2", "the first record is not a Header of profile ros2");
  const schemas = new Map(), channels = new Map(), streamed = [];
  let chunks = 0, dataEnd, footer;
  for (const r of records) {
    if (r.type === "Schema") schemas.set(r.id, r);
    else if (r.type === "Channel") channels.set(r.id, r);
    else if (r.type === "Message") streamed.push(r);
    else if (r.type === "Chunk") ++chunks;
    else if (r.type === "DataEnd") dataEnd = r;
    else if (r.type === "Footer") footer = r;
  }
  expect(dataEnd && footer && footer.summaryStart > 0n, "no Data End or no summary");
  // The data section CRC (neither reader checks it).
  const dataEndOffset = Number(footer.summaryStart) - 13;
  expect(dataEnd.dataSectionCrc !== 0, "Data End has no CRC");
  expect(crc32(bytes.subarray(0, dataEndOffset)) === dataEnd.dataSectionCrc, "data section CRC mismatch");

  // Every schema parses, every message decodes, all its bytes consumed.
  const readers = new Map();
  for (const [id, s] of schemas) {
    expect(s.encoding === "ros2msg", `schema ${s.name}: encoding ${s.encoding}`);
    readers.set(id, new MessageReader(parse(new TextDecoder().decode(s.data), { ros2: true })));
  }
  const counts = new Map();
  for (const m of streamed) {
    const ch = channels.get(m.channelId);
    expect(ch.messageEncoding === "cdr" && ch.metadata.has("offered_qos_profiles"), `${ch.topic}: not a ros2-profile channel`);
    const reader = readers.get(ch.schemaId);
    const where = `${ch.topic} at ${m.logTime}`;
    const decoded = reader.readMessage(m.data);
    expect(reader.lastReadByteLength() === m.data.length, `${where}: ${m.data.length - reader.lastReadByteLength()} bytes left after decoding`);
    sane(schemas.get(ch.schemaId).name, decoded, where);
    if (decoded.header) expect(BigInt(decoded.header.stamp.sec) * 1000000000n + BigInt(decoded.header.stamp.nanosec) === m.logTime, `${where}: stamp != log time`);
    counts.set(ch.topic, (counts.get(ch.topic) || 0) + 1);
  }
  for (const e of expectations) {
    const [topic, n] = e.split("=");
    expect((counts.get(topic) || 0) === Number(n), `${topic}: ${counts.get(topic) || 0} messages, expected ${n}`);
  }

  // The index: summary, statistics, and the same messages through the chunk indexes.
  const handle = await fs.promises.open(bagPath, "r");
  const indexed = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
  expect(indexed.chunkIndexes.length === chunks, `${indexed.chunkIndexes.length} chunk indexes for ${chunks} chunks`);
  expect(indexed.statistics && indexed.statistics.messageCount === BigInt(streamed.length), "statistics message count");
  expect(indexed.statistics.chunkCount === chunks, "statistics chunk count");
  for (const [id, n] of indexed.statistics.channelMessageCounts)
    expect(Number(n) === streamed.filter((m) => m.channelId === id).length, `statistics count of channel ${id}`);
  expect(indexed.channelsById.size === channels.size && indexed.schemasById.size === schemas.size, "summary channels/schemas");
  const viaIndex = [];
  for await (const m of indexed.readMessages()) viaIndex.push(m);
  expect(viaIndex.length === streamed.length, `the index gives ${viaIndex.length} messages, the stream ${streamed.length}`);
  const key = (m) => `${m.logTime}/${m.channelId}/${m.sequence}`;
  const byKey = new Map(streamed.map((m) => [key(m), m]));
  for (const m of viaIndex) {
    const s = byKey.get(key(m));
    expect(s && Buffer.compare(Buffer.from(s.data), Buffer.from(m.data)) === 0, `message ${key(m)} differs through the index`);
  }
  for (let i = 1; i < viaIndex.length; ++i) expect(viaIndex[i - 1].logTime <= viaIndex[i].logTime, "index order");
  const firstChunk = indexed.chunkIndexes[0];
  await handle.close();

  // The checks bite: a flipped byte in the first chunk's records, and one in the summary.
  const chunkByte = Number(firstChunk.chunkStartOffset) + Number(firstChunk.chunkLength) - 16;
  const corrupt = Uint8Array.from(bytes);
  corrupt[chunkByte] ^= 0x55;
  let threw = false;
  try {
    streamRecords(corrupt, decompressHandlers);
  } catch (e) {
    threw = true;
  }
  expect(threw, "a flipped byte in the first chunk went unnoticed by McapStreamReader");
  const summaryCorrupt = Uint8Array.from(bytes);
  summaryCorrupt[Number(footer.summaryStart) + 20] ^= 0x01;
  threw = false;
  try {
    await McapIndexedReader.Initialize({ readable: new TempBuffer(summaryCorrupt), decompressHandlers });
  } catch (e) {
    threw = /CRC/.test(String(e));
  }
  expect(threw, "a flipped byte in the summary went unnoticed by McapIndexedReader");
  const compressions = [...new Set(indexed.chunkIndexes.map((c) => c.compression || "none"))].join(",");
  console.log(`check_mcap: ${bagPath}: OK (${records.length} records, ${streamed.length} messages, ${chunks} chunks [${compressions}], ` +
              `${schemas.size} schemas, ${[...counts].map(([t, n]) => `${t} ${n}`).join(", ")})`);
}

// --- a bag as a ROS 2 driver stack records it -----------------------------------------------
const HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME = "int32 sec\nuint32 nanosec\n";
const SEP = "\n" + "=".repeat(80) + "\n";
const SCHEMAS = {
  "sensor_msgs/msg/PointCloud2":
    "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\nuint32 point_step\n" +
    "uint32 row_step\nuint8[] data\nbool is_dense\n" + SEP + "MSG: std_msgs/Header\n" + HEADER + SEP +
    "MSG: builtin_interfaces/Time\n" + TIME + SEP + "MSG: sensor_msgs/PointField\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
  "nav_msgs/msg/Odometry":
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n" +
    SEP + "MSG: std_msgs/Header\n" + HEADER + SEP + "MSG: builtin_interfaces/Time\n" + TIME + SEP +
    "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n" + SEP +
    "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n" + SEP + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" +
    SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n" + SEP +
    "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n" + SEP +
    "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n" + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n",
  "tf2_msgs/msg/TFMessage":
    "geometry_msgs/TransformStamped[] transforms\n" + SEP + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\n" +
    "string child_frame_id\nTransform transform\n" + SEP + "MSG: std_msgs/Header\n" + HEADER + SEP + "MSG: builtin_interfaces/Time\n" +
    TIME + SEP + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n" + SEP +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n" + SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
};
const QOS = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n";

async function write(bagPath, expectedPath) {
  const out = new TempBuffer();
  const writer = new McapWriter({ writable: out, chunkSize: 64 * 1024 });
  await writer.start({ profile: "ros2", library: "check_mcap.cjs (@mcap/core)" });
  const channel = {};
  const writers = {};
  for (const [topic, type] of [["/velodyne_points", "sensor_msgs/msg/PointCloud2"], ["/odom", "nav_msgs/msg/Odometry"], ["/tf_static", "tf2_msgs/msg/TFMessage"]]) {
    const schemaId = await writer.registerSchema({ name: type, encoding: "ros2msg", data: new TextEncoder().encode(SCHEMAS[type]) });
    channel[topic] = await writer.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map([["offered_qos_profiles", QOS]]) });
    writers[topic] = new MessageWriter(parse(SCHEMAS[type], { ros2: true }));
  }
  const t0 = 1700000000n * 1000000000n;
  let sequence = 0;
  const put = async (topic, ns, msg) =>
    writer.addMessage({ channelId: channel[topic], sequence: sequence++, logTime: ns, publishTime: ns, data: writers[topic].writeMessage(msg) });
  const stamp = (ns) => ({ sec: Number(ns / 1000000000n), nanosec: Number(ns % 1000000000n) });
  await put("/tf_static", t0, { transforms: [{ header: { stamp: stamp(t0), frame_id: "base_link" }, child_frame_id: "velodyne",
    transform: { translation: { x: 0.1, y: 0, z: 0.75 }, rotation: { x: 0, y: 0, z: 0, w: 1 } } }] });
  const expected = { frames: [], lidar_z: 0.75, lidar_x: 0.1 };
  // Odometry at 20 Hz; scans at 10 Hz in the driver's padded layout: x y z _ intensity ring _ time (32 bytes).
  for (let k = 0; k <= 60; ++k) {
    const ns = t0 + BigInt(k) * 50000000n;
    await put("/odom", ns, { header: { stamp: stamp(ns), frame_id: "odom" }, child_frame_id: "base_link",
      pose: { pose: { position: { x: 0.01 * k, y: 0, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } }, covariance: new Array(36).fill(0) },
      twist: { twist: { linear: { x: 0.2, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }, covariance: new Array(36).fill(0) } });
  }
  for (let s = 0; s < 30; ++s) {
    const ns = t0 + 25000000n + BigInt(s) * 100000000n;  // between two odometry messages
    const points = [];
    for (let i = 0; i < 360; ++i) {
      const a = (i * Math.PI) / 180, c = Math.cos(a), sn = Math.sin(a), d = 6 / Math.max(Math.abs(c), Math.abs(sn));
      for (const z of [-0.5, 0.5, 1.5]) points.push([Math.fround(d * c), Math.fround(d * sn), Math.fround(z), Math.fround((i % 100) + 0.5), i % 32, Math.fround(i * 1e-4)]);
    }
    const data = new Uint8Array(points.length * 32);
    const view = new DataView(data.buffer);
    points.forEach((p, i) => {
      const o = 32 * i;
      view.setFloat32(o, p[0], true); view.setFloat32(o + 4, p[1], true); view.setFloat32(o + 8, p[2], true);
      view.setFloat32(o + 16, p[3], true); view.setUint16(o + 20, p[4], true); view.setFloat32(o + 24, p[5], true);
    });
    const field = (name, offset, datatype) => ({ name, offset, datatype, count: 1 });
    await put("/velodyne_points", ns, { header: { stamp: stamp(ns), frame_id: "velodyne" }, height: 1, width: points.length,
      fields: [field("x", 0, 7), field("y", 4, 7), field("z", 8, 7), field("intensity", 16, 7), field("ring", 20, 4), field("time", 24, 7)],
      is_bigendian: false, point_step: 32, row_step: 32 * points.length, data, is_dense: true });
    if (s % 10 === 0) expected.frames.push({ t_s: Number(ns - t0 - 25000000n) / 1e9, x: 0.01 * (0.5 + 2 * s), points: s === 0 ? points : undefined });
  }
  await writer.end();
  fs.writeFileSync(bagPath, out.get());
  fs.writeFileSync(expectedPath, JSON.stringify(expected));
  console.log(`check_mcap: wrote ${bagPath} with @mcap/core's McapWriter (${sequence} messages)`);
}

function checkImport(dir, expectedPath) {
  const expected = JSON.parse(fs.readFileSync(expectedPath, "utf8"));
  const frames = fs.readFileSync(path.join(dir, "sensor/frames.csv"), "utf8").trim().split("\n").slice(1);
  expect(frames.length === expected.frames.length, `${frames.length} frames, expected ${expected.frames.length} (--every 10)`);
  const slam = fs.readFileSync(path.join(dir, "sensor/slam.txt"), "utf8").trim().split("\n").filter((l) => !l.startsWith("#"));
  expected.frames.forEach((f, k) => {
    const t = Number(frames[k].split(",")[1]);
    expect(Math.abs(t - f.t_s) < 1e-9, `frame ${k}: t_s ${t}, expected ${f.t_s}`);
    const x = Number(slam[k].split(" ")[1]);
    expect(Math.abs(x - f.x) < 1e-9, `frame ${k}: slam x ${x}, expected ${f.x} (interpolated between two odometry messages)`);
  });
  const calibration = fs.readFileSync(path.join(dir, "sensor/calibration.yaml"), "utf8");
  expect(calibration.includes("T_base_lidar: {translation_m: [0.1, 0, 0.75]"), "T_base_lidar from /tf_static");
  const pcd = fs.readFileSync(path.join(dir, "sensor/scans/000000.pcd"));
  const dataAt = pcd.indexOf("DATA binary\n") + 12;
  const head = pcd.subarray(0, dataAt).toString();
  expect(head.includes("FIELDS x y z intensity ring time\n") && head.includes("SIZE 4 4 4 4 2 4\n"), "PCD fields");
  const pts = expected.frames[0].points;
  expect(pcd.length - dataAt === 22 * pts.length, `PCD data ${pcd.length - dataAt} bytes for ${pts.length} points`);
  pts.forEach((p, i) => {
    const o = dataAt + 22 * i;
    const got = [pcd.readFloatLE(o), pcd.readFloatLE(o + 4), pcd.readFloatLE(o + 8), pcd.readFloatLE(o + 12), pcd.readUInt16LE(o + 16), pcd.readFloatLE(o + 18)];
    for (let j = 0; j < 6; ++j) expect(got[j] === p[j], `point ${i} value ${j}: ${got[j]}, expected ${p[j]}`);
  });
  console.log(`check_mcap: ${dir}: OK (${frames.length} frames, ${pts.length} points of frame 0 bit for bit)`);
}

(async () => {
  if (mode === "check") await check(args[0], args.slice(1));
  else if (mode === "write") await write(args[0], args[1]);
  else if (mode === "check-import") checkImport(args[0], args[1]);
  else fail(`unknown mode ${mode}`);
})().catch((e) => fail(e && e.stack ? e.stack : String(e)));
