// Runs the Khronos glTF-Validator (npm gltf-validator, a devDependency of web/package.json, installed into
// web/node_modules by scripts/setup.sh with npm ci) on .glb files: `node validate.mjs NODE_MODULES FILE...`
// (NODE_MODULES: that folder; this script lives outside web/). Prints one JSON line per file,
// {"file", "validator", "errors", "warnings", "infos", "hints", "info" (the validator's asset summary: draw
// calls, animations, ...), "messages": [{"code", "severity", "pointer", "message"}]} (every issue), and exits 1 when any file has an error or cannot be read, 0 otherwise.
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
import path from "node:path";

const [nodeModules, ...files] = process.argv.slice(2);
const validator = createRequire(path.join(path.resolve(nodeModules), "index.js"))("gltf-validator");

const severities = ["error", "warning", "info", "hint"];
let failed = false;
for (const file of files) {
  try {
    const bytes = new Uint8Array(await readFile(file));
    const report = await validator.validateBytes(bytes, { maxIssues: 0 });
    const issues = report.issues;
    const messages = issues.messages.map((m) => ({
      code: m.code,
      severity: severities[m.severity] ?? String(m.severity),
      pointer: m.pointer ?? null,
      message: m.message,
    }));
    console.log(JSON.stringify({
      file,
      validator: report.validatorVersion,
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      infos: issues.numInfos,
      hints: issues.numHints,
      info: report.info ?? null,
      messages,
    }));
    if (issues.numErrors > 0) failed = true;
  } catch (e) {
    console.log(JSON.stringify({ file, errors: 1, messages: [{ code: "READ", severity: "error", message: String(e) }] }));
    failed = true;
  }
}
process.exit(failed ? 1 : 0);
