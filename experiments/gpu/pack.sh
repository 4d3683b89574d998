#!/usr/bin/env bash
# Pack a folder of results into few files for the trip back from the GPU machine, which returns at
# most 8 files of 16 MiB (64 MiB together): one gzip'd tar, split into 15 MiB parts, written to $OUT
# as NAME.tgz.partNN. Files matching DROP_LAST (a glob) go in last and are left out once the tar
# would pass MAX_MB (default 58). Join here with: cat NAME.tgz.part* | tar xz
#   bash experiments/gpu/pack.sh SRC_DIR NAME
set -uo pipefail
src=$1 name=$2
MAX_MB=${MAX_MB:-58}
: "${OUT:?set OUT}"
list=$(mktemp)
( cd "$src" && find . -type f ! -name "${DROP_LAST:-__none__}" | sort ) > "$list"
tar czf /tmp/$name.tgz -C "$src" -T "$list"
if [ -n "${DROP_LAST:-}" ]; then
  for f in $(cd "$src" && find . -type f -name "$DROP_LAST" | sort); do
    echo "$f" >> "$list"
    tar czf /tmp/$name.next.tgz -C "$src" -T "$list"
    if [ $(stat -c %s /tmp/$name.next.tgz) -gt $((MAX_MB * 1024 * 1024)) ]; then echo "left out $f"; sed -i '$d' "$list"; continue; fi
    mv /tmp/$name.next.tgz /tmp/$name.tgz
  done
fi
split -b 15M -d /tmp/$name.tgz "$OUT/$name.tgz.part"
ls -la "$OUT"
