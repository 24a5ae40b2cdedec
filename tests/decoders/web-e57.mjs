// Decodes an E57 file with web-e57 (an E57 reader compiled to WebAssembly, from npm) to XYZ text,
// a line "x y z red green blue" per point (8-bit colour): the independent check of what lsproj writes.
// Usage: NODE_PATH=... node tests/decoders/web-e57.mjs INPUT.e57 OUTPUT.xyz   (from scripts/decoders.sh)
import { promises as fs } from "fs";
import { createRequire } from "module";
import path from "path";
import { pathToFileURL } from "url";
const dir = path.dirname(createRequire(import.meta.url).resolve("web-e57"));
const bg = await import(pathToFileURL(path.join(dir, "e57_bg.js")).href);
const wasm = await fs.readFile(path.join(dir, "e57_bg.wasm"));
const { instance } = await WebAssembly.instantiate(wasm, { "./e57_bg.js": bg });
bg.__wbg_set_wasm(instance.exports);
const [, , input, output] = process.argv;
await fs.writeFile(output, bg.convertE57(new Uint8Array(await fs.readFile(input)), "XYZ"));
