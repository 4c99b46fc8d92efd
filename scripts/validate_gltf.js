#!/usr/bin/env node
// Validates a .glb / .gltf with the Khronos glTF-Validator and prints its report.
//   node scripts/validate_gltf.js [--strict] FILE
// Exit 0: no errors (and with --strict no warnings either); 1: issues; 2: usage or unreadable file;
// 77: the validator package is not installed (scripts/setup.sh installs gltf-validator into tools/node_modules).
'use strict';
const fs = require('fs');
const path = require('path');

const args = process.argv.slice(2);
const strict = args.includes('--strict');
const files = args.filter((a) => a !== '--strict');
if (files.length !== 1) {
  console.error('usage: node scripts/validate_gltf.js [--strict] FILE');
  process.exit(2);
}

let validator;
for (const where of [path.join(__dirname, '..', 'tools', 'node_modules', 'gltf-validator'), 'gltf-validator']) {
  try {
    validator = require(where);
    break;
  } catch (e) {
    // try the next place
  }
}
if (!validator) {
  console.log('SKIP: the gltf-validator package is not installed (scripts/setup.sh puts it in tools/node_modules)');
  process.exit(77);
}

const file = files[0];
let bytes;
try {
  bytes = new Uint8Array(fs.readFileSync(file));
} catch (e) {
  console.error(`validate_gltf: cannot read ${file}: ${e.message}`);
  process.exit(2);
}

validator.validateBytes(bytes, { uri: path.basename(file), maxIssues: 100 }).then(
  (report) => {
    const i = report.issues;
    console.log(`glTF-Validator ${report.validatorVersion}: ${file}`);
    console.log(`  errors ${i.numErrors}, warnings ${i.numWarnings}, infos ${i.numInfos}, hints ${i.numHints}`);
    for (const m of i.messages) {
      const sev = ['error', 'warning', 'info', 'hint'][m.severity] || m.severity;
      console.log(`  ${sev} ${m.code} at ${m.pointer || m.offset}: ${m.message}`);
    }
    if (report.info) console.log(`  info: ${JSON.stringify(report.info)}`);
    const failed = i.numErrors > 0 || (strict && i.numWarnings > 0);
    process.exit(failed ? 1 : 0);
  },
  (error) => {
    console.error(`validate_gltf: the validator could not read ${file}: ${error}`);
    process.exit(1);
  });
