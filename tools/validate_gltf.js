#!/usr/bin/env node
// Runs the Khronos glTF-Validator (npm package gltf-validator) on each file given and prints
// its summary; exits 1 if any file has errors.
//   npm install --prefix /tmp/gv gltf-validator && NODE_PATH=/tmp/gv/node_modules node tools/validate_gltf.js assets/*.gltf
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function main() {
  let failed = 0;
  for (const file of process.argv.slice(2)) {
    const data = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(data, {
      uri: file,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, d) => (err ? reject(err) : resolve(new Uint8Array(d))));
        }),
    });
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
    for (const m of i.messages.filter((m) => m.severity <= 1)) console.log(`  ${m.code} ${m.pointer || ''}: ${m.message}`);
    if (i.numErrors > 0) failed++;
  }
  process.exit(failed ? 1 : 0);
}
main().catch((e) => { console.error(e); process.exit(2); });
