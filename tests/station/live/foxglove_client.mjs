// A client this project did not write: @foxglove/ws-protocol's FoxgloveClient (with the `ws`
// WebSocket under node) against `rov-station sim --realtime --live`. Usage:
//   NODE_PATH=<dir>/node_modules node foxglove_client.mjs ws://127.0.0.1:PORT
// Prints one JSON line per step ("step": name, ...) and exits 0 when every step passed,
// 1 with {"error": ...} otherwise. The Python test (test_live_node.py) reads the lines.
import { createRequire } from "node:module";
import path from "node:path";

const require = createRequire(path.join(process.env.ROV_WS_CLIENT_DIR, "package.json"));
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const url = process.argv[2];
const say = (obj) => process.stdout.write(JSON.stringify(obj) + "\n");
const fail = (error) => { say({ error: String(error) }); process.exit(1); };
setTimeout(() => fail("timed out after 60 s"), 60000).unref();

// foxglove-sdk 0.30 speaks foxglove.sdk.v1; the package's own SUPPORTED_SUBPROTOCOL
// (foxglove.websocket.v1) alone is refused with HTTP 400, so offer both.
const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const decoder = new TextDecoder();

const channels = new Map();   // topic -> channel
const services = new Map();   // name -> service
const subs = new Map();       // subscription id -> topic
const latest = new Map();     // topic -> { t, msg }
const params = new Map();     // request id -> { name: value }
const replies = new Map();    // call id -> parsed JSON
const statuses = [];
const waiters = [];

function poke() {
  for (let i = waiters.length - 1; i >= 0; i--) {
    if (waiters[i].cond()) { waiters[i].resolve(); waiters.splice(i, 1); }
  }
}
function until(cond, what, ms = 30000) {
  return new Promise((resolve, reject) => {
    if (cond()) return resolve();
    const w = { cond, resolve };
    waiters.push(w);
    setTimeout(() => reject(new Error(`waited ${ms} ms for ${what}`)), ms).unref();
  });
}

client.on("error", (e) => fail(e?.message ?? e));
client.on("advertise", (list) => { for (const c of list) channels.set(c.topic, c); poke(); });
client.on("advertiseServices", (list) => { for (const s of list) services.set(s.name, s); poke(); });
client.on("status", (s) => { statuses.push(s.message); poke(); });
client.on("parameterValues", (m) => {
  if (m.id !== undefined) params.set(m.id, Object.fromEntries(m.parameters.map((p) => [p.name, p.value])));
  poke();
});
client.on("message", (m) => {
  const text = decoder.decode(m.data);
  latest.set(subs.get(m.subscriptionId), { t: m.timestamp, msg: JSON.parse(text) });
  poke();
});
client.on("serviceCallResponse", (r) => { replies.set(r.callId, JSON.parse(decoder.decode(r.data))); poke(); });

let nextCall = 1;
async function call(name, body = {}) {
  const callId = nextCall++;
  client.sendServiceCallRequest({
    serviceId: services.get(name).id, callId, encoding: "json",
    data: new TextEncoder().encode(JSON.stringify(body)),
  });
  await until(() => replies.has(callId), `the ${name} reply`);
  return replies.get(callId);
}
async function setParam(id, name, value) {
  client.setParameters([{ name, value }], id);
  await until(() => params.has(id), `parameterValues ${id}`);
  return params.get(id);
}
const depth = () => latest.get("/vehicle/state")?.msg.depth_m;

try {
  await until(() => channels.has("/vehicle/state") && services.has("estop"), "advertise");
  say({ step: "connected", subprotocol: ws.protocol, topics: [...channels.keys()].sort(), services: [...services.keys()].sort() });

  for (const topic of ["/vehicle/state", "/safety", "/thrusters"]) subs.set(client.subscribe(channels.get(topic).id), topic);
  await until(() => typeof depth() === "number", "a /vehicle/state message with a depth");
  say({ step: "state", depth_m: depth(), schema: channels.get("/vehicle/state").schemaName });

  client.getParameters([], "all");
  await until(() => params.has("all"), "the parameter list");
  say({ step: "parameters", names: Object.keys(params.get("all")).sort(), depth_m: params.get("all")["setpoint.depth_m"] });

  const set = await setParam("set", "setpoint.depth_m", 0.8);
  await until(() => Math.abs(depth() - 0.8) < 0.1, "the vehicle at 0.8 m", 40000);
  say({ step: "setpoint", echoed: set["setpoint.depth_m"], depth_m: depth(), state: latest.get("/safety").msg.state });

  const bad = await setParam("bad", "setpoint.depth_m", 1e6);
  await until(() => statuses.some((s) => s.includes("setpoint.depth_m")), "a refusal status");
  say({ step: "refusal", echoed: bad["setpoint.depth_m"], status: statuses.find((s) => s.includes("setpoint.depth_m")) });

  const stop = await call("estop");
  await until(() => latest.get("/safety").msg.state === "ESTOP", "/safety ESTOP");
  const at = latest.get("/safety").t;
  await until(() => latest.get("/thrusters").t > at, "a /thrusters message after the e-stop");
  say({ step: "estop", reply: stop, pwm_us: latest.get("/thrusters").msg.thrusters.map((t) => t.pwm_us) });

  const arm = await call("arm");
  say({ step: "arm_after_estop", reply: arm });
  client.close();
  process.exit(0);
} catch (e) {
  fail(e?.message ?? e);
}
