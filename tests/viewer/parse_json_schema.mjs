// Runs the viewer's own parseJsonSchema (from the @foxglove/studio-base npm package's
// prebuilt bundle) over schemas read as JSON from stdin: {"name": {schema}, ...}.
// Prints {"name": {"ok": true, "datatypes": {...}} | {"ok": false, "error": "..."}}.
// Usage: node parse_json_schema.mjs PATH/TO/node_modules/@foxglove/studio-base < schemas.json
import fs from "node:fs";
import path from "node:path";

const MARKER = "// CONCATENATED MODULE: ../mcap-support/src/parseJsonSchema.ts";
const pkg = process.argv[2];
const assets = path.join(pkg, "assets");
const candidates = fs
  .readdirSync(assets)
  .filter((f) => f.endsWith(".js"))
  .map((f) => path.join(assets, f))
  .sort((a, b) => fs.statSync(a).size - fs.statSync(b).size);
let source;
for (const file of candidates) {
  const text = fs.readFileSync(file, "utf8");
  const at = text.indexOf(MARKER);
  if (at < 0) continue;
  const start = text.indexOf("function parseJsonSchema(", at);
  const end = text.indexOf("\n// EXTERNAL MODULE", start);
  source = text.slice(start, end);
  break;
}
if (!source) {
  console.error(`parseJsonSchema not found in ${assets}`);
  process.exit(3);
}
const base64 = {
  length: () => {
    throw new Error("base64 not expected in these schemas");
  },
};
const parseJsonSchema = new Function("base64", `${source}\nreturn parseJsonSchema;`)(base64);
const input = JSON.parse(fs.readFileSync(0, "utf8"));
const out = {};
for (const [name, schema] of Object.entries(input)) {
  try {
    const { datatypes } = parseJsonSchema(schema, schema.title ?? name);
    out[name] = { ok: true, datatypes: Object.fromEntries(datatypes) };
  } catch (err) {
    out[name] = { ok: false, error: String(err.message ?? err) };
  }
}
process.stdout.write(JSON.stringify(out));
