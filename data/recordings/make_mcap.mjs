// Writes vine.mcap with the official MCAP writer (@mcap/core) and CDR encoder (@foxglove/cdr):
// three 5x-undersampled vine frames as sensor_msgs/msg/PointCloud2 the way the ROS 2 RealSense
// wrapper publishes them (rgb a FLOAT32 holding the packed bytes, padded 32-byte points, no
// label), one labeled FLOAT64 cloud on a second topic, and the camera poses on /tf and /tf_static.
// Usage: node make_mcap.mjs OUT.mcap FRAME1.pcd FRAME2.pcd ... (binary PCDs of unveil undersample)
import { McapWriter } from "@mcap/core";
import { CdrWriter } from "@foxglove/cdr";
import zstdCodec from "zstd-codec";
import fs from "node:fs";

function readBinaryPcd(path) {
  const buf = fs.readFileSync(path);
  const marker = buf.indexOf("DATA binary\n");
  const header = buf.subarray(0, marker).toString("latin1");
  const get = (key) => header.split("\n").find((l) => l.startsWith(key + " ")).split(" ").slice(1);
  const fields = get("FIELDS"), sizes = get("SIZE").map(Number), counts = get("COUNT").map(Number);
  const offsets = {};
  let step = 0;
  fields.forEach((f, i) => { offsets[f] = step; step += sizes[i] * counts[i]; });
  const n = Number(get("POINTS")[0]);
  const data = buf.subarray(marker + "DATA binary\n".length, marker + "DATA binary\n".length + n * step);
  if (offsets.rgb === undefined) offsets.rgb = offsets.rgba;
  return { n, step, offsets, data };
}

const TF_SCHEMA = "geometry_msgs/TransformStamped[] transforms\n";
const PC2_SCHEMA = "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n" +
  "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n";

function header(w, sec, nsec, frame) { w.int32(sec); w.uint32(nsec); w.string(frame); }

function tfMessage(list) {
  const w = new CdrWriter();
  w.sequenceLength(list.length);
  for (const t of list) {
    header(w, t.sec, t.nsec, t.parent);
    w.string(t.child);
    for (const v of [...t.p, ...t.q]) w.float64(v);
  }
  return w.data;
}

function pointCloud2(sec, nsec, frame, height, width, fields, step, data) {
  const w = new CdrWriter();
  header(w, sec, nsec, frame);
  w.uint32(height); w.uint32(width);
  w.sequenceLength(fields.length);
  for (const [name, offset, datatype] of fields) { w.string(name); w.uint32(offset); w.uint8(datatype); w.uint32(1); }
  w.uint8(0); w.uint32(step); w.uint32(step * width);
  w.sequenceLength(data.length); w.uint8Array(data);
  w.uint8(0);
  return w.data;
}

// The RealSense layout: x y z at 0 4 8, rgb at 16, 32 bytes a point; fields listed out of order.
function realsenseCloud(pcd) {
  const out = Buffer.alloc(pcd.n * 32);
  for (let i = 0; i < pcd.n; ++i) {
    pcd.data.copy(out, i * 32, i * pcd.step + pcd.offsets.x, i * pcd.step + pcd.offsets.x + 12);
    pcd.data.copy(out, i * 32 + 16, i * pcd.step + pcd.offsets.rgb, i * pcd.step + pcd.offsets.rgb + 4);
  }
  return out;
}

// FLOAT64 x y z at 0 8 16, label UINT32 at 24, rgba UINT32 at 28: two rows (organized), so an odd
// last point is left out.
function labeledCloud(pcd) {
  const n = pcd.n - (pcd.n % 2);
  const out = Buffer.alloc(n * 32);
  for (let i = 0; i < n; ++i) {
    const b = i * pcd.step;
    for (let k = 0; k < 3; ++k) out.writeDoubleLE(pcd.data.readFloatLE(b + pcd.offsets.x + 4 * k), i * 32 + 8 * k);
    pcd.data.copy(out, i * 32 + 24, b + pcd.offsets.label, b + pcd.offsets.label + 4);
    pcd.data.copy(out, i * 32 + 28, b + pcd.offsets.rgb, b + pcd.offsets.rgb + 4);
  }
  return out;
}

// The camera (base_link -> camera_link) at time index s: a slow arc, so interpolation matters.
function cameraPose(s) {
  const a = 0.05 * s, half = a / 2;
  return { p: [0.4 + 0.01 * s, -0.02 * s, 0.3], q: [0, Math.sin(half), 0, Math.cos(half)] };
}

async function main() {
  const [out, ...frames] = process.argv.slice(2);
  const zstd = await new Promise((resolve) => zstdCodec.ZstdCodec.run((z) => resolve(new z.Simple())));
  const chunks = [];
  let position = 0n;
  const writable = { position: () => position, write: async (b) => { chunks.push(Buffer.from(b)); position += BigInt(b.length); } };
  const writer = new McapWriter({ writable, chunkSize: 256 * 1024,
    compressChunk: (d) => ({ compression: "zstd", compressedData: zstd.compress(d, 3) }) });
  await writer.start({ profile: "ros2", library: "unveil data/recordings/make_mcap.mjs" });
  const tfSchema = await writer.registerSchema({ name: "tf2_msgs/msg/TFMessage", encoding: "ros2msg", data: Buffer.from(TF_SCHEMA) });
  const pcSchema = await writer.registerSchema({ name: "sensor_msgs/msg/PointCloud2", encoding: "ros2msg", data: Buffer.from(PC2_SCHEMA) });
  const channel = (topic, schemaId) => writer.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map() });
  const tfStatic = await channel("/tf_static", tfSchema), tf = await channel("/tf", tfSchema);
  const points = await channel("/camera/camera/depth/color/points", pcSchema), labeled = await channel("/camera/labeled", pcSchema);
  const t0 = 1700000000n, ns = (sec, nsec) => BigInt(sec) * 1000000000n + BigInt(nsec);
  let seq = 0;
  const add = (channelId, sec, nsec, data) =>
    writer.addMessage({ channelId, sequence: seq++, logTime: ns(sec, nsec), publishTime: ns(sec, nsec), data });
  await add(tfStatic, Number(t0), 0, tfMessage([
    { sec: Number(t0), nsec: 0, parent: "world", child: "base_link", p: [0.1, 0.2, 0.8], q: [0, 0, Math.sin(0.15), Math.cos(0.15)] },
    { sec: Number(t0), nsec: 0, parent: "camera_link", child: "camera_color_optical_frame", p: [0, 0.015, 0], q: [-0.5, 0.5, -0.5, 0.5] }]));
  for (let k = 0; k < frames.length; ++k) {
    const pcd = readBinaryPcd(frames[k]);
    const sec = Number(t0), nsec = 100000000 + 200000000 * k;
    for (const [s, dn] of [[2 * k, -50000000], [2 * k + 1, 50000000]]) {
      const c = cameraPose(s);
      await add(tf, sec, nsec + dn, tfMessage([{ sec, nsec: nsec + dn, parent: "base_link", child: "camera_link", ...c }]));
    }
    const rs = [["rgb", 16, 7], ["x", 0, 7], ["z", 8, 7], ["y", 4, 7]];
    await add(points, sec, nsec + 1000, pointCloud2(sec, nsec, "camera_color_optical_frame", 1, pcd.n, rs, 32, realsenseCloud(pcd)));
    if (k === 0) {
      const lf = [["x", 0, 8], ["y", 8, 8], ["z", 16, 8], ["label", 24, 6], ["rgba", 28, 6]];
      await add(labeled, sec, nsec + 2000, pointCloud2(sec, nsec, "camera_color_optical_frame", 2, Math.floor(pcd.n / 2), lf, 32, labeledCloud(pcd)));
    }
  }
  await writer.end();
  fs.writeFileSync(out + ".tmp", Buffer.concat(chunks));
  fs.renameSync(out + ".tmp", out);
}

main();
