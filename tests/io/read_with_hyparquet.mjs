// Reads a Parquet file with the independent JavaScript reader hyparquet (plus
// hyparquet-compressors for Snappy/Zstd when installed) and prints it as JSON:
//   {"num_rows": N, "created_by": "...", "columns": [...], "rows": [{column: value, ...}, ...]}
// INT64 values (BigInt in hyparquet) are printed as decimal strings.
//
// Usage: node read_with_hyparquet.mjs <dir> <file.parquet>
// where <dir>/node_modules holds hyparquet (e.g. after `npm install hyparquet
// hyparquet-compressors` in <dir>). Used by tests/io/hyparquet_test.cpp.
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [dir, file] = process.argv.slice(2);
if (!dir || !file) {
  console.error('usage: node read_with_hyparquet.mjs <dir with node_modules> <file.parquet>');
  process.exit(2);
}

// Resolves a package's ESM entry point inside <dir>/node_modules (ESM imports ignore NODE_PATH).
async function importPackage(name) {
  const root = path.join(dir, 'node_modules', name);
  const pkg = JSON.parse(readFileSync(path.join(root, 'package.json'), 'utf8'));
  // Follows the "exports" conditions Node itself would pick (node, import, default).
  const pick = (target) => {
    if (typeof target === 'string') return target;
    if (!target || typeof target !== 'object') return undefined;
    for (const condition of ['node', 'import', 'default']) {
      const found = pick(target[condition]);
      if (found) return found;
    }
    return undefined;
  };
  const exportsField = pkg.exports && (pkg.exports['.'] ?? pkg.exports);
  const entry = pick(exportsField) || pkg.main || 'index.js';
  return import(pathToFileURL(path.join(root, entry)).href);
}

const { parquetMetadata, parquetReadObjects, parquetSchema } = await importPackage('hyparquet');
let compressors;
try {
  ({ compressors } = await importPackage('hyparquet-compressors'));
} catch {
  compressors = undefined;  // hyparquet alone still reads Snappy
}

const bytes = readFileSync(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const metadata = parquetMetadata(buffer);
const rows = await parquetReadObjects({ file: buffer, compressors });
const columns = parquetSchema(metadata).children.map((child) => child.element.name);
const json = JSON.stringify(
  { num_rows: Number(metadata.num_rows), created_by: metadata.created_by, columns, rows },
  (key, value) => (typeof value === 'bigint' ? value.toString() : value));
process.stdout.write(json + '\n');
