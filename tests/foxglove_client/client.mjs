// The live view's test client (driven by tests/foxglove_client.sh): real
// Foxglove WebSocket protocol clients against a running
// `boomsim simulate --live`, all in one Node process:
//
// * main: @foxglove/ws-protocol's FoxgloveClient over `ws`, offering the
//   subprotocol foxglove.sdk.v1 (the one the Rust server accepts);
//   subscribes to every advertised channel, decodes every message with
//   @foxglove/rosmsg2-serialization from the schema the server advertised
//   (parsed by @foxglove/rosmsg), keeps the raw bytes for the comparison
//   with the MCAP written in the same run, reads the parameters (and tries
//   to set one), and publishes with client publish in `cdr`: one speed
//   command, then bad input (an unknown topic, a json channel, a Twist
//   schema, a 10-byte payload, a NaN command);
// * stall: subscribes to everything, then stops reading its socket for
//   good (the server must drop it or its data, not wait for it);
// * vanish: subscribes to everything and cuts its TCP connection mid-run;
// * old: offers only the older subprotocol name foxglove.websocket.v1.
//
// Usage: node client.mjs ws://127.0.0.1:PORT OUT.json SPEED
// Writes OUT.json when the server closes the main connection (end of run).

import { writeFileSync } from "node:fs";

import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

// CommonJS packages: their exports come as one default object.
const { parse } = rosmsg;
const { MessageReader, MessageWriter } = serialization;
const { FoxgloveClient } = wsProtocol;

const [url, outPath, speedText] = process.argv.slice(2);
const commandSpeed = Number(speedText);
const SUBPROTOCOL = "foxglove.sdk.v1";
// Publish the command once a state at or after this simulated time arrives.
const COMMAND_AFTER_NS = 500_000_000n;

const out = {
  subprotocol: null,
  channels: [],
  messages: [],
  decodeErrors: [],
  times: [],
  statuses: [],
  parameters: null,
  parametersAfterSet: null,
  command: null,
  badInputSent: [],
  stall: { subscribed: 0, closed: false },
  vanish: { received: 0, cut: false },
  old: null,
};

const json = (value) =>
  JSON.parse(JSON.stringify(value, (_k, v) => (typeof v === "bigint" ? v.toString() : v)));

function float64Cdr(value) {
  const def = parse("float64 data", { ros2: true });
  return new MessageWriter(def).writeMessage({ data: value });
}

function subscribeAll(client, channels) {
  for (const ch of channels) {
    client.subscribe(ch.id);
  }
}

// ---- main client --------------------------------------------------------
const mainWs = new WebSocket(url, [SUBPROTOCOL]);
const main = new FoxgloveClient({ ws: mainWs });
const readers = new Map();
const topics = new Map();
let commandChannel = null;
let badInputDone = false;

main.on("open", () => {
  out.subprotocol = mainWs.protocol;
  main.getParameters([], "all");
});
main.on("serverInfo", (info) => {
  out.serverInfo = json(info);
});
main.on("status", (s) => out.statuses.push(json(s)));
main.on("parameterValues", (p) => {
  if (p.id === "all") {
    out.parameters = json(p.parameters);
    main.setParameters([{ name: "solver.time_step", value: 1.0 }], "set");
  } else if (p.id === "set") {
    out.parametersAfterSet = json(p.parameters);
  }
});
main.on("advertise", (channels) => {
  for (const ch of channels) {
    out.channels.push(json(ch));
    topics.set(ch.id, ch.topic);
    try {
      readers.set(ch.id, new MessageReader(parse(ch.schema, { ros2: true })));
    } catch (e) {
      out.decodeErrors.push(`${ch.topic}: schema: ${e}`);
    }
  }
  subscribeAll(main, channels);
});
const subscriptionChannel = new Map();
const origSubscribe = main.subscribe.bind(main);
main.subscribe = (channelId) => {
  const id = origSubscribe(channelId);
  subscriptionChannel.set(id, channelId);
  return id;
};
main.on("time", (t) => out.times.push(t.timestamp.toString()));
main.on("message", ({ subscriptionId, timestamp, data }) => {
  const channelId = subscriptionChannel.get(subscriptionId);
  const topic = topics.get(channelId);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  const entry = {
    topic,
    logTime: timestamp.toString(),
    data: Buffer.from(bytes).toString("base64"),
  };
  try {
    const msg = readers.get(channelId).readMessage(bytes);
    if (topic === "/boom/state") {
      entry.decoded = json({
        stamp: msg.header.stamp,
        frame_id: msg.header.frame_id,
        step: msg.step,
        deployed_length: msg.deployed_length,
        applied_speed: msg.applied_speed,
        commanded_speed: msg.commanded_speed,
        rejected_commands: msg.rejected_commands,
        clamped_commands: msg.clamped_commands,
        x: Array.from(msg.x),
      });
    } else if (topic === "/boom/deploy_speed" || topic === "/boom/base_rate") {
      entry.decoded = { data: Number.isNaN(msg.data) ? "NaN" : msg.data };
    } else if (topic === "/clock") {
      entry.decoded = json({ clock: msg.clock });
    } else if (topic === "/boom/tip_pose") {
      entry.decoded = json({ position: msg.pose.position, stamp: msg.header.stamp });
    }
  } catch (e) {
    out.decodeErrors.push(`${topic}: ${e}`);
  }
  out.messages.push(entry);
  if (topic === "/boom/state" && commandChannel === null && timestamp >= COMMAND_AFTER_NS) {
    sendCommandAndBadInput();
  }
});
main.on("error", (e) => out.decodeErrors.push(`client error: ${e}`));
main.on("close", () => {
  writeFileSync(outPath, JSON.stringify(out));
  process.exit(0);
});

function sendCommandAndBadInput() {
  commandChannel = main.advertise({
    topic: "/boom/deploy_speed",
    encoding: "cdr",
    schemaName: "std_msgs/msg/Float64",
  });
  // Advertise, then send once the server has had the advertisement.
  setTimeout(() => {
    main.sendMessage(commandChannel, float64Cdr(commandSpeed));
    out.command = { speed: commandSpeed, afterState: out.messages.at(-1).logTime };
    setTimeout(sendBadInput, 300);
  }, 50);
}

function sendBadInput() {
  const unknown = main.advertise({
    topic: "/boom/not_a_command",
    encoding: "cdr",
    schemaName: "std_msgs/msg/Float64",
  });
  const asJson = main.advertise({
    topic: "/boom/deploy_speed",
    encoding: "json",
    schemaName: "std_msgs/msg/Float64",
  });
  const twist = main.advertise({
    topic: "/boom/deploy_speed",
    encoding: "cdr",
    schemaName: "geometry_msgs/msg/Twist",
  });
  setTimeout(() => {
    main.sendMessage(unknown, float64Cdr(0.01));
    main.sendMessage(asJson, new TextEncoder().encode(JSON.stringify({ data: 0.01 })));
    main.sendMessage(twist, new Uint8Array(52));
    main.sendMessage(commandChannel, float64Cdr(0.01).subarray(0, 10));
    main.sendMessage(commandChannel, float64Cdr(Number.NaN));
    out.badInputSent = ["unknown topic", "json", "twist", "10 bytes", "NaN"];
    badInputDone = true;
  }, 50);
}

// ---- a client that stops reading ----------------------------------------
const stallWs = new WebSocket(url, [SUBPROTOCOL]);
const stall = new FoxgloveClient({ ws: stallWs });
stall.on("advertise", (channels) => {
  subscribeAll(stall, channels);
  out.stall.subscribed += channels.length;
  // Never read again: the kernel buffers fill, then the server's queue.
  setTimeout(() => stallWs._socket.pause(), 100);
});
stall.on("close", () => {
  out.stall.closed = true;
});
stall.on("error", () => {});

// ---- a client that vanishes mid-run -------------------------------------
const vanishWs = new WebSocket(url, [SUBPROTOCOL]);
const vanish = new FoxgloveClient({ ws: vanishWs });
vanish.on("advertise", (channels) => {
  subscribeAll(vanish, channels);
  setTimeout(() => {
    out.vanish.cut = true;
    vanishWs.terminate();
  }, 400);
});
vanish.on("message", () => {
  out.vanish.received += 1;
});
vanish.on("error", () => {});

// ---- a client offering only the old subprotocol name --------------------
const oldWs = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
oldWs.on("unexpected-response", (_req, res) => {
  out.old = { offered: FoxgloveClient.SUPPORTED_SUBPROTOCOL, status: res.statusCode };
  oldWs.terminate();
});
oldWs.on("open", () => {
  out.old = { offered: FoxgloveClient.SUPPORTED_SUBPROTOCOL, accepted: oldWs.protocol };
  oldWs.close();
});
oldWs.on("error", () => {});

// Give up (and say so) if the run never ends.
setTimeout(() => {
  out.decodeErrors.push(`timeout: the server did not close the connection (bad input sent: ${badInputDone})`);
  writeFileSync(outPath, JSON.stringify(out));
  process.exit(2);
}, 120_000);
