// Validate a glTF/GLB file with the Khronos glTF validator (npm gltf-validator); prints the report's
// issue counts and messages as JSON. Usage: node validate_gltf.js FILE  (NODE_PATH must find the package)
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, {
  uri: path.basename(file),
  externalResourceFunction: (uri) => Promise.reject(new Error('external resource ' + uri)),
}).then((report) => {
  const issues = report.issues;
  console.log(JSON.stringify({
    errors: issues.numErrors, warnings: issues.numWarnings, infos: issues.numInfos, hints: issues.numHints,
    messages: issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`),
  }));
}).catch((e) => { console.error(String(e)); process.exit(2); });
