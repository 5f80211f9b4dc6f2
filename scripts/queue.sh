#!/usr/bin/env bash
# Run experiment commands one after another (two runs on 2 cores slow each other several-fold).
#   scripts/queue.sh QUEUE_FILE   -- each line: NAME<TAB>COMMAND; logs go to runs/NAME.log
# Lines are read afresh after each command, so the queue can be extended while it runs;
# a line whose log already exists is skipped.
set -u
queue=$1
while true; do
  line=$(while IFS=$'\t' read -r name cmd; do
           [[ -z "$name" || "$name" == \#* ]] && continue
           [[ -e "runs/$name.log" ]] || { printf '%s\t%s\n' "$name" "$cmd"; break; }
         done < "$queue")
  [[ -z "$line" ]] && break
  name=${line%%$'\t'*}; cmd=${line#*$'\t'}
  echo "$(date -u +%FT%TZ) start $name: $cmd" >> runs/queue.log
  bash -c "$cmd" > "runs/$name.log" 2>&1
  echo "$(date -u +%FT%TZ) end $name rc=$?" >> runs/queue.log
done
