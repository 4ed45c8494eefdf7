// Validates Kubernetes manifests against the API's OpenAPI schemas (npm kubernetes-models),
// offline: the schema check `kubectl apply --dry-run=client` makes, without an API server to
// fetch the schemas from.
// Usage: node validate_k8s.mjs NODE_MODULES_DIR MANIFESTS.yaml
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";

const [modules, manifests] = process.argv.slice(2);
const load = (file) => import(pathToFileURL(path.join(modules, file)).href);
const yaml = (await load("js-yaml/dist/js-yaml.mjs")).default;

// apiVersion/kind -> the module of its model, as the package lays them out.
const modelFile = (apiVersion, kind) => {
  const [group, version] = apiVersion.includes("/") ? apiVersion.split("/") : ["", apiVersion];
  return path.join("kubernetes-models", group, version, `${kind}.js`);
};

let failed = 0;
const documents = yaml.loadAll(fs.readFileSync(manifests, "utf8")).filter(Boolean);
for (const doc of documents) {
  const name = `${doc.kind}/${doc.metadata?.name}`;
  const file = modelFile(doc.apiVersion, doc.kind);
  if (!fs.existsSync(path.join(modules, file))) {
    console.error(`validate_k8s: ${name}: no schema for ${doc.apiVersion} ${doc.kind}`);
    failed++;
    continue;
  }
  const Model = (await load(file))[doc.kind];
  try {
    new Model(doc).validate();
  } catch (error) {
    console.error(`validate_k8s: ${name}: ${error.message}`);
    failed++;
  }
}
if (failed > 0) process.exit(1);
console.log(`validate_k8s: ${documents.length} resources valid against the API's schemas`);
