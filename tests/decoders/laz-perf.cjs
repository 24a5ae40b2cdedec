// Decodes a LAZ file with laz-perf (the reference C++ LASzip decoder compiled to WASM, from npm) and
// writes its point records raw to OUTPUT: the independent check of what lsproj writes.
// Usage: node tests/decoders/laz-perf.cjs INPUT.laz OUTPUT   (laz-perf from scripts/decoders.sh)
const fs = require('fs');
const { createLazPerf } = require('laz-perf');
(async () => {
  const [input, output] = process.argv.slice(2);
  const LazPerf = await createLazPerf();
  const bytes = fs.readFileSync(input);
  const filePtr = LazPerf._malloc(bytes.length);
  LazPerf.HEAPU8.set(bytes, filePtr);
  const laszip = new LazPerf.LASZip();
  laszip.open(filePtr, bytes.length);
  const n = laszip.getCount(), len = laszip.getPointLength();
  const pointPtr = LazPerf._malloc(len);
  const out = Buffer.alloc(n * len);
  for (let i = 0; i < n; ++i) {
    laszip.getPoint(pointPtr);
    out.set(LazPerf.HEAPU8.subarray(pointPtr, pointPtr + len), i * len);
  }
  fs.writeFileSync(output, out);
  console.log(JSON.stringify({ points: n, point_length: len, format: laszip.getPointFormat() }));
})().catch((e) => { console.error(e); process.exit(1); });
