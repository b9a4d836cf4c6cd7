// Runs Foxglove's own channel parser (parseChannel / parseJsonSchema of its mcap-support package, as
// published compiled in @foxglove/studio-base) on the channels and messages of a dumped run log, and
// resolves a layout's message paths against the datatypes it returns. Driven by tools/foxglove_check.py.
//
//   node tools/foxglove_check.js MCAP_SUPPORT.js DUMP.json [LAYOUT.json]
//
// Prints one line per channel and per problem; exit 1 when a channel fails to parse, a message fails to
// deserialize, or a layout path does not resolve (or never yields a value).
"use strict";

const fs = require("fs");

const [supportPath, dumpPath, layoutPath] = process.argv.slice(2);
const { parseChannel } = require(supportPath);
const dump = JSON.parse(fs.readFileSync(dumpPath, "utf8"));
let problems = 0;
const fail = (text) => {
  problems += 1;
  console.log(`  FAIL ${text}`);
};

const parsed = new Map(); // topic -> {rootType, datatypes, messages: [decoded]}
for (const channel of dump.channels) {
  const schema = channel.schema && {
    name: channel.schema.name,
    encoding: channel.schema.encoding,
    data: Buffer.from(channel.schema.data, "base64"),
  };
  let result;
  try {
    result = parseChannel({ messageEncoding: channel.messageEncoding, schema });
  } catch (err) {
    fail(`${channel.topic} (${schema && schema.name}): the viewer drops the topic: ${err.message}`);
    continue;
  }
  const decoded = [];
  let errors = 0;
  for (const data of dump.messages[channel.id] || []) {
    try {
      decoded.push(result.deserialize(Buffer.from(data, "base64")));
    } catch (err) {
      if (errors++ < 3) fail(`${channel.topic}: a message does not deserialize: ${err.message}`);
    }
  }
  parsed.set(channel.topic, { rootType: schema.name, datatypes: result.datatypes, messages: decoded });
  console.log(`  ok   ${channel.topic.padEnd(18)} ${schema.name.padEnd(26)} ${String(decoded.length).padStart(6)} messages, ` +
              `${result.datatypes.size} datatypes`);
}

// ------------------------------------------------------------------ the layout's message paths
function splitPath(path) {
  // "/topic{a==1}.b.c[0]{d=='x'}.e" -> {topic, steps: [{name, filters}]} (first step: the message itself)
  const m = /^(\/[A-Za-z0-9_/-]+)(.*)$/.exec(path);
  if (!m) return undefined;
  const steps = [{ name: undefined, filters: [] }];
  const re = /\.([A-Za-z0-9_]+)|\[(\d*):?(\d*)\]|\{([A-Za-z0-9_.]+)==([^}]*)\}/g;
  let rest = m[2];
  let match;
  let consumed = 0;
  while ((match = re.exec(rest)) !== null) {
    if (match.index !== consumed) return undefined;
    consumed = re.lastIndex;
    if (match[1] !== undefined) steps.push({ name: match[1], filters: [] });
    else if (match[4] !== undefined) steps[steps.length - 1].filters.push({ path: match[4].split("."), value: JSON.parse(match[5].replace(/'/g, '"')) });
  }
  return consumed === rest.length ? { topic: m[1], steps } : undefined;
}

function resolve(datatypes, rootType, steps) {
  let type = rootType;
  for (const step of steps.slice(1)) {
    const def = (datatypes.get(type) || { definitions: [] }).definitions.find((d) => d.name === step.name && !d.isConstant);
    if (!def) return `${type} has no field ${step.name}`;
    type = def.isComplex ? def.type : undefined;
  }
  return undefined;
}

function valuesOf(messages, steps) {
  let n = 0;
  for (const msg of messages) {
    let v = msg;
    for (const step of steps) {
      if (step.name !== undefined) v = v == undefined ? undefined : v[step.name];
      if (v == undefined) break;
      for (const f of step.filters) {
        let x = v;
        for (const k of f.path) x = x == undefined ? undefined : x[k];
        if (x == undefined || x != f.value) v = undefined; // eslint-disable-line eqeqeq (the viewer compares with ==)
      }
      if (v == undefined) break;
    }
    if (typeof v === "number") n += 1;
  }
  return n;
}

if (layoutPath) {
  const layout = JSON.parse(fs.readFileSync(layoutPath, "utf8"));
  console.log(`layout ${layoutPath}`);
  for (const [panel, config] of Object.entries(layout.configById)) {
    const kind = panel.split("!")[0];
    const topics = [];
    const paths = [];
    if (kind === "Plot") {
      paths.push(...config.paths.map((p) => p.value));
      if (config.xAxisPath) paths.push(config.xAxisPath.value);
    } else if (kind === "3D") topics.push(...Object.keys(config.topics));
    else if (kind === "Image") topics.push(config.imageMode.imageTopic);
    else if (kind === "RosOut") topics.push(config.topicToRender);
    else if (kind === "RawMessages") topics.push(config.topicPath);
    if (!config.foxglovePanelTitle) fail(`${panel}: no foxglovePanelTitle`);
    for (const topic of topics) {
      const p = parsed.get(topic);
      if (!p) fail(`${panel}: no topic ${topic} the viewer can read`);
      else if (p.messages.length === 0) fail(`${panel}: ${topic} has no message`);
    }
    for (const path of paths) {
      const split = splitPath(path);
      const p = split && parsed.get(split.topic);
      if (!split) fail(`${panel}: cannot read the path ${path}`);
      else if (!p) fail(`${panel}: ${path}: no topic ${split.topic} the viewer can read`);
      else {
        const why = resolve(p.datatypes, p.rootType, split.steps);
        const n = why ? 0 : valuesOf(p.messages, split.steps);
        if (why) fail(`${panel}: ${path}: ${why}`);
        else if (n === 0) fail(`${panel}: ${path}: no value to plot in the log`);
        else console.log(`  ok   ${panel.padEnd(20)} ${path} (${n} values)`);
      }
    }
  }
}
console.log(problems === 0 ? "the viewer's parser takes every channel and message" : `${problems} problem(s)`);
process.exit(problems === 0 ? 0 : 1);
