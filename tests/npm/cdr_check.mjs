// Cross-checks Corral's ROS 2 CDR against @foxglove/rosmsg2-serialization.
// DIR holds, per message type NAME, NAME.msg (Corral's ros2msg definition),
// NAME.json (the message's fields) and NAME.cdr (Corral's encoding). For each
// this decodes NAME.cdr with the definition parsed by @foxglove/rosmsg and
// compares every field with NAME.json (no bytes left over but the padding
// the encapsulation header announces), then encodes NAME.json into
// NAME.theirs.cdr for Corral's decoder to read back.
// Usage: node cdr_check.mjs DIR NAME...; exit status 1 with the first mismatch.
import { parse } from "@foxglove/rosmsg";
import { MessageReader, MessageWriter } from "@foxglove/rosmsg2-serialization";
import { readFile, writeFile } from "node:fs/promises";
import path from "node:path";

const [dir, ...names] = process.argv.slice(2);

// Typed arrays as plain arrays, for comparison with JSON.
function plain(v) {
  if (ArrayBuffer.isView(v)) return Array.from(v);
  if (Array.isArray(v)) return v.map(plain);
  if (v && typeof v === "object") {
    return Object.fromEntries(Object.entries(v).map(([k, x]) => [k, plain(x)]));
  }
  return v;
}
function diff(got, want, at) {
  if (Array.isArray(want)) {
    if (!Array.isArray(got) || got.length !== want.length) return `${at}: length ${got?.length} != ${want.length}`;
    for (let i = 0; i < want.length; ++i) {
      const d = diff(got[i], want[i], `${at}[${i}]`);
      if (d) return d;
    }
    return "";
  }
  if (want && typeof want === "object") {
    for (const k of Object.keys(want)) {
      const d = diff(got?.[k], want[k], `${at}.${k}`);
      if (d) return d;
    }
    if (got && Object.keys(got).length !== Object.keys(want).length) {
      return `${at}: fields ${Object.keys(got)} != ${Object.keys(want)}`;
    }
    return "";
  }
  return Object.is(got, want) ? "" : `${at}: ${got} != ${want}`;
}
// JSON arrays of bytes as Uint8Array where the definition says uint8[].
function typed(v, defs, type) {
  const bare = (t) => (t ?? "").replace("/msg/", "/");
  const def = defs.find((d) => bare(d.name) === bare(type));
  if (!def) throw new Error(`no definition of '${type}'`);
  const out = {};
  for (const f of def.definitions) {
    if (f.isConstant) continue;
    const x = v[f.name];
    if (f.isComplex) out[f.name] = f.isArray ? x.map((e) => typed(e, defs, f.type)) : typed(x, defs, f.type);
    else if (f.isArray && (f.type === "uint8" || f.type === "int8")) out[f.name] = Uint8Array.from(x);
    else out[f.name] = x;
  }
  return out;
}

const results = {};
for (const name of names) {
  const text = await readFile(path.join(dir, `${name}.msg`), "utf8");
  const defs = parse(text, { ros2: true });
  const want = JSON.parse(await readFile(path.join(dir, `${name}.json`), "utf8"));
  const ours = await readFile(path.join(dir, `${name}.cdr`));
  const reader = new MessageReader(defs);
  const got = plain(reader.readMessage(ours));
  const d = diff(got, want, name);
  if (d) {
    console.error(`${name}.cdr decoded: ${d}`);
    process.exit(1);
  }
  // Trailing bytes only as the padding to 4 bytes that the encapsulation
  // header's options announce in their low two bits (DDS-XTypes 7.6.3.1.2).
  const trailing = ours.length - reader.lastReadByteLength();
  const padding = ours[3] & 3;
  if (trailing !== 0 && (trailing !== padding || ours.subarray(ours.length - trailing).some((b) => b !== 0))) {
    console.error(`${name}.cdr: ${trailing} trailing bytes after the message (options announce ${padding})`);
    process.exit(1);
  }
  const theirs = new MessageWriter(defs).writeMessage(typed(want, defs, ""));
  await writeFile(path.join(dir, `${name}.theirs.cdr`), theirs);
  results[name] = { ours: ours.length, theirs: theirs.length };
}
console.log(JSON.stringify(results));
