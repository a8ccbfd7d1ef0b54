// A Foxglove WebSocket client we did not write (npm @foxglove/ws-protocol over npm ws),
// connected to a live enclose monitor. Driven by tests/foxglove.rs.
//
// Usage: node live.js URL OUT.ndjson N
// Subscribes to every advertised /enclose/* channel, decodes each message as JSON, and
// writes one NDJSON line per message in validate.js's input format ({"schema", "topic",
// "recorded_schema": the channel's advertised schema, "data"}). Exits 0 once it has N
// messages on /enclose/scene and on /enclose/invariants and one on /enclose/paths, printing
// {"advertised": [{topic, encoding, schemaName, schemaEncoding}], "received": {topic: n},
// "undecodable": n}; exits 1 if the server closes first, or after 120 s.
"use strict";
const fs = require("fs");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { WebSocket } = require("ws");

const [url, outPath, nArg] = process.argv.slice(2);
const need = Number(nArg);
const out = fs.createWriteStream(outPath);
const channels = new Map(); // subscription id -> channel
const summary = { advertised: [], received: {}, undecodable: 0 };
const decoder = new TextDecoder();

let finished = false;
function done(code, why) {
  if (finished) return;
  finished = true;
  if (why) summary.why = why;
  out.end((err) => {
    if (err) {
      summary.why = `${summary.why || ""} writing ${outPath}: ${err.message}`;
      code = 1;
    }
    console.log(JSON.stringify(summary));
    process.exit(code);
  });
}

function complete() {
  const r = summary.received;
  return (r["/enclose/scene"] || 0) >= need && (r["/enclose/invariants"] || 0) >= need &&
    (r["/enclose/paths"] || 0) >= 1;
}

// The client library names the protocol "foxglove.websocket.v1"; the foxglove SDK's server
// (0.30) names the same v1 messages "foxglove.sdk.v1" and refuses other names (HTTP 400).
// Offer both, as the Foxglove app does; the server picks its own.
const client = new FoxgloveClient({
  ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]),
});
client.on("advertise", (advertised) => {
  for (const ch of advertised) {
    summary.advertised.push({
      topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName,
      schemaEncoding: ch.schemaEncoding,
    });
    if (ch.topic.startsWith("/enclose/")) channels.set(client.subscribe(ch.id), ch);
  }
});
client.on("message", ({ subscriptionId, data }) => {
  // Messages already on their way when we close still arrive: once done, the output stream
  // is ending, and a write after its end errors it, which ran end's callback (and exit)
  // before the lines written so far reached the file (issue 22's CI: 101 counted, 98 in it).
  if (finished) return;
  const ch = channels.get(subscriptionId);
  if (!ch) return;
  let parsed;
  try {
    parsed = JSON.parse(decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)));
  } catch (e) {
    summary.undecodable += 1;
    return;
  }
  summary.received[ch.topic] = (summary.received[ch.topic] || 0) + 1;
  out.write(JSON.stringify({
    schema: ch.schemaName, topic: ch.topic, recorded_schema: JSON.parse(ch.schema), data: parsed,
  }) + "\n");
  if (complete()) {
    client.close();
    done(0);
  }
});
client.on("error", (e) => done(1, `error: ${e && e.message}`));
client.on("close", () => done(complete() ? 0 : 1, "the server closed the connection first"));
setTimeout(() => done(1, "timed out after 120 s"), 120000).unref();
