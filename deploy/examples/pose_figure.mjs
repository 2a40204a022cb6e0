#!/usr/bin/env node
// pose_figure: a dsond client in JavaScript with nothing but fetch (Node 18
// or later, or a browser page served by dsond itself; other origins need
// CORS).
//
// It finds the demo figure and its scene instance through the search, poses
// the figure (raises the left arm, bends the forearm, sets a dial) with one
// POST /v1/transforms, prints where the left arm's bones end up, checks
// that each bone's local matrix times its parent's world matrix is its
// world matrix (the layout is column-major, glTF order, as three.js's
// Matrix4.fromArray reads it), asks again with the ETag to show that an
// unchanged answer costs a 304, and can save the picture of the pose.
//
//     node deploy/examples/pose_figure.mjs [--url http://127.0.0.1:8080] [--svg pose.svg] [--json]
//
// With `make run` going it needs no arguments. --json prints one JSON
// object (what tests/examples_check.sh compares) instead of the table.
import { writeFile } from "node:fs/promises";

// The pose: channel keys as DSON URIs (FILE#ID?PROPERTY) or NODE?PROPERTY;
// angles in degrees, lengths in cm; a dial's key ends in ?value.
const POSE = {
  "l_upperarm?rotation/z": 50,
  "l_forearm?rotation/y": -60,
  "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value": 0.5,
};
const ARM = ["l_shoulder", "l_upperarm", "l_forearm", "l_hand"];

function option(name, fallback) {
  const at = process.argv.indexOf(name);
  return at >= 0 && at + 1 < process.argv.length ? process.argv[at + 1] : fallback;
}

// A problem+json answer becomes an Error with its code and detail.
async function call(base, path, body, headers = {}) {
  const init = { headers: { ...headers } };
  if (body !== undefined) {
    init.method = "POST";
    init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  const response = await fetch(base + path, init);
  if (response.status === 304) return { status: 304, headers: response.headers, body: null };
  if (!response.ok) {
    const problem = await response.json().catch(() => ({}));
    throw new Error(`${response.status} ${problem.code}: ${problem.detail}`);
  }
  return { status: response.status, headers: response.headers, body: response };
}

// 4x4 column-major product a . b (element [column * 4 + row]).
function multiply(a, b) {
  const out = new Array(16).fill(0);
  for (let column = 0; column < 4; column++)
    for (let row = 0; row < 4; row++)
      for (let k = 0; k < 4; k++) out[column * 4 + row] += a[k * 4 + row] * b[column * 4 + k];
  return out;
}

async function main() {
  const base = option("--url", "http://127.0.0.1:8080").replace(/\/$/, "");
  const svgPath = option("--svg", null);
  const asJson = process.argv.includes("--json");

  // Discovery: every figure in the cache, definitions and scene instances.
  const search = await (await call(base, "/v1/nodes?" + new URLSearchParams({ type: "figure" }))).body.json();
  const figure = search.nodes.find((n) => n.kind === "definition" && n.name === "DemoFigure");
  const instances = search.nodes.filter((n) => n.kind === "instance" && n.definition === figure.uri);

  // One query for the posed figure, with local matrices.
  const query = { figure: figure.uri, channels: POSE, include: ["local"] };
  const first = await call(base, "/v1/transforms", query);
  const etag = first.headers.get("ETag");
  const answer = await first.body.json();
  const nodes = Object.fromEntries(answer.nodes.map((n) => [n.id, n]));
  const byUri = Object.fromEntries(answer.nodes.map((n) => [n.uri, n]));

  // parent world x local = world, for every node (column-major 4x4).
  let worst = 0;
  for (const node of answer.nodes) {
    const parent = byUri[node.parent];
    const world = parent ? multiply(parent.matrix, node.local_matrix) : node.local_matrix;
    world.forEach((v, i) => (worst = Math.max(worst, Math.abs(v - node.matrix[i]))));
  }

  // The same request again with the ETag: nothing changed, so 304 and no body.
  const again = await call(base, "/v1/transforms", query, { "If-None-Match": etag });

  if (svgPath) {
    const params = new URLSearchParams({ figure: figure.uri });
    for (const [key, value] of Object.entries(POSE)) params.append(key, String(value));
    const picture = await call(base, "/v1/transforms.svg?" + params);
    await writeFile(svgPath, await picture.body.text());
  }

  const result = {
    figure: figure.uri,
    pose: POSE,
    instances: instances.map((n) => n.uri),
    positions: Object.fromEntries(ARM.map((bone) => [bone, nodes[bone].position])),
    local_hand: nodes.l_hand.local_matrix,
    worst_local_error: worst,
    etag_revalidation: again.status,
    unmatched: answer.unmatched,
  };
  if (asJson) {
    console.log(JSON.stringify(result));
    return;
  }
  console.log(`figure ${figure.uri} (instances: ${result.instances.join(", ") || "none"})`);
  console.log("posed with " + Object.entries(POSE).map(([k, v]) => `${k} = ${v}`).join(", "));
  for (const bone of ARM) {
    const [x, y, z] = nodes[bone].position;
    console.log(`  ${bone.padEnd(11)} at (${x.toFixed(3)}, ${y.toFixed(3)}, ${z.toFixed(3)}) cm`);
  }
  console.log(`parent x local = world to within ${worst.toExponential(1)} for all ${answer.nodes.length} nodes`);
  console.log(`asking again with If-None-Match: ${again.status}`);
  if (svgPath) console.log(`picture saved to ${svgPath}`);
}

main().catch((error) => {
  console.error(`pose_figure: ${error.message}${error.cause ? " (" + error.cause.message + ")" : ""}`);
  process.exit(1);
});
