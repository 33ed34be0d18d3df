// Runs the Khronos glTF validator on each file named on the command line and prints one JSON
// line per file: {"file", "numErrors", "numWarnings", "numInfos", "errors": [...first messages]}.
// Used by tests/gltf_validator.rs; external resources are refused (our GLBs must be
// self-contained).
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

for (const file of process.argv.slice(2)) {
  let report;
  try {
    const bytes = new Uint8Array(await readFile(file));
    report = await validator.validateBytes(bytes, {
      uri: file,
      maxIssues: 200,
      externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
    });
  } catch (e) {
    console.log(JSON.stringify({ file, numErrors: -1, errors: [String(e)], warnings: [] }));
    continue;
  }
  const issues = report.issues;
  const errors = issues.messages
    .filter((m) => m.severity === 0)
    .slice(0, 10)
    .map((m) => `${m.code} ${m.pointer ?? ""}: ${m.message}`);
  const warnings = issues.messages
    .filter((m) => m.severity === 1)
    .slice(0, 10)
    .map((m) => `${m.code} ${m.pointer ?? ""}: ${m.message}`);
  console.log(
    JSON.stringify({
      file,
      numErrors: issues.numErrors,
      numWarnings: issues.numWarnings,
      numInfos: issues.numInfos,
      errors,
      warnings,
    }),
  );
}
