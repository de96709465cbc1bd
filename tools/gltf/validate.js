// Validate a .glb with the Khronos glTF validator (npm gltf-validator).
// Usage: node validate.js FILE.glb   -> prints the report's issue counts as
// JSON on stdout; exit 0 when the file has no errors, 1 otherwise.
'use strict';
const fs = require('fs');
const validator = require('gltf-validator');
const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(bytes, { maxIssues: 100 }).then((report) => {
  const i = report.issues;
  const out = {
    numErrors: i.numErrors,
    numWarnings: i.numWarnings,
    numInfos: i.numInfos,
    messages: i.messages.filter((m) => m.severity === 0).map((m) => m.code + ': ' + m.message),
    validatorVersion: report.validatorVersion,
  };
  console.log(JSON.stringify(out));
  process.exit(i.numErrors === 0 ? 0 : 1);
}, (err) => {
  console.error('validation failed: ' + err);
  process.exit(2);
});
