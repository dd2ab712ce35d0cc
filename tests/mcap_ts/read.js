// Second, independent MCAP reader for the tests: @mcap/core (TypeScript, Foxglove) on Node.
// Usage: node read.js FILE.mcap  ->  one JSON object on stdout:
//   {"topics": {topic: {"count", "encoding", "schema_encoding", "first_seq", "last_seq"}},
//    "metadata": {name: {...}}, "footer": true|false}
const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");

async function main() {
  const decompressHandlers = await loadDecompressHandlers();
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(fs.readFileSync(process.argv[2]));
  const schemas = new Map();
  const channels = new Map();
  const topics = {};
  const metadata = {};
  let footer = false;
  for (let rec; (rec = reader.nextRecord()); ) {
    if (rec.type === "Schema") schemas.set(rec.id, rec);
    else if (rec.type === "Channel") channels.set(rec.id, rec);
    else if (rec.type === "Metadata") metadata[rec.name] = Object.fromEntries(rec.metadata);
    else if (rec.type === "Footer") footer = true;
    else if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      const t = (topics[ch.topic] ??= {
        count: 0, encoding: ch.messageEncoding,
        schema_encoding: ch.schemaId ? schemas.get(ch.schemaId).encoding : "",
        first_seq: null, last_seq: null,
      });
      t.count += 1;
      if (ch.messageEncoding === "json") {
        const doc = JSON.parse(new TextDecoder().decode(rec.data));
        if (t.first_seq === null) t.first_seq = doc.seq;
        t.last_seq = doc.seq;
      }
    }
  }
  if (!reader.done()) throw new Error("trailing bytes: the file is not complete");
  process.stdout.write(JSON.stringify({ topics, metadata, footer }));
}

main().catch((e) => { console.error(String(e)); process.exit(1); });
