// Validates Foxglove well-known messages against the official JSON Schemas of the npm
// package @foxglove/schemas, with ajv (neither written by us). Driven by tests/foxglove.rs.
//
// Input (argv[2]): NDJSON, one line per message: {"schema": "foxglove.SceneUpdate",
// "topic": "/enclose/scene", "recorded_schema": {...} | null, "data": {...}}.
// `recorded_schema` is the JSON Schema the MCAP file carries for that channel: for a
// `foxglove.*` schema it must be the package's own, key for key; any other schema (our own
// JSON topics, e.g. enclose.InvariantsFrame) is validated against the recorded one.
// Output (stdout): one JSON line {"valid": n, "invalid": n, "schema_mismatch": n,
// "unknown_schema": n, "by_schema": {...}, "errors": [first few]}. Exit 0 iff all valid.
"use strict";
const fs = require("fs");
const util = require("util");
const Ajv = require("ajv");
const Ajv2020 = require("ajv/dist/2020");
const schemas = require("@foxglove/schemas/jsonschema");

const ajv = new Ajv({ allErrors: true, strict: true });
// Our own schemas come from schemars: draft 2020-12, with formats like "uint64" that ajv
// does not know.
const own = new Ajv2020({ allErrors: true, strict: false, validateFormats: false });
const validators = {};
const out = { valid: 0, invalid: 0, schema_mismatch: 0, unknown_schema: 0, by_schema: {}, errors: [] };

function validatorFor(name, recorded) {
  if (!name.startsWith("foxglove.")) {
    if (!(name in validators)) validators[name] = recorded ? { schema: recorded, validate: own.compile(recorded) } : null;
    return validators[name];
  }
  if (!(name in validators)) {
    const short = name.startsWith("foxglove.") ? name.slice("foxglove.".length) : null;
    const schema = short && schemas[short];
    validators[name] = schema ? { schema, validate: ajv.compile(schema) } : null;
  }
  return validators[name];
}

const lines = fs.readFileSync(process.argv[2], "utf8").split("\n").filter((l) => l.length > 0);
for (const [i, line] of lines.entries()) {
  const m = JSON.parse(line);
  const v = validatorFor(m.schema, m.recorded_schema);
  if (!v) {
    out.unknown_schema += 1;
    if (out.errors.length < 5) out.errors.push({ line: i, schema: m.schema, error: "not in @foxglove/schemas, and no schema recorded" });
    continue;
  }
  if (m.recorded_schema !== null && !util.isDeepStrictEqual(m.recorded_schema, v.schema)) {
    out.schema_mismatch += 1;
    if (out.errors.length < 5) out.errors.push({ line: i, schema: m.schema, error: "recorded schema differs from the package's" });
  }
  out.by_schema[m.schema] = (out.by_schema[m.schema] || 0) + 1;
  if (v.validate(m.data)) {
    out.valid += 1;
  } else {
    out.invalid += 1;
    if (out.errors.length < 5) out.errors.push({ line: i, topic: m.topic, errors: v.validate.errors.slice(0, 3) });
  }
}
console.log(JSON.stringify(out));
process.exit(out.invalid + out.schema_mismatch + out.unknown_schema === 0 ? 0 : 1);
