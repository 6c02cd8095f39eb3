"""Give bench-collection answers written before answers stated their model's content sha256
that digest, where the model file now in the collection is the one they were solved on.

Usage: python benchmarks/answer_content_digests.py [COLLECTION]   (default: collection)

An answer names the model file's sha256 as stored (gzipped). The same model gzipped at another
level has other bytes, and bench-collection then solved it again. For each answer without
``content_sha256`` this decompresses the file it names and gzips it again at each level 1-9
(no name, no timestamp, as the export does); where one of them hashes to the answer's
``file_sha256``, the file holds the very model the answer was solved on, and the answer gets
the sha256 of that content. Nothing else of an answer changes; bench-collection checks its
point again when it reads it.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import sys
from pathlib import Path

from bendbench.ground.errors import FormatError
from bendbench.ground.jsonio import load_json, write_json
from bendbench.ground.names import inside


def regzipped_digests(content: bytes) -> set[str]:
    """The sha256 of ``content`` gzipped at every level 1-9 (no name, mtime 0)."""
    out = set()
    for level in range(1, 10):
        buf = io.BytesIO()
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0,
                           compresslevel=level) as g:
            g.write(content)
        out.add(hashlib.sha256(buf.getvalue()).hexdigest())
    return out


def main() -> int:
    """Add the digests; print how many answers were read and given one."""
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "collection")
    n = added = 0
    for p in sorted((root / "bench" / "answers").glob("*.json")):
        a = load_json(p)
        n += 1
        try:  # a name from the answer: only a file under the collection's models/
            f = inside(root / "models", root / str(a.get("file", "")), f"{p.name}: file")
        except FormatError:
            continue
        if a.get("content_sha256") or not f.is_file() or f.suffix != ".gz":
            continue
        content = gzip.decompress(f.read_bytes())
        if a.get("file_sha256") in regzipped_digests(content):
            a["content_sha256"] = hashlib.sha256(content).hexdigest()
            write_json(p, a)
            added += 1
    print(f"{n} answers read, {added} given the content sha256 of the model they were "
          "solved on")
    return 0


if __name__ == "__main__":
    sys.exit(main())
