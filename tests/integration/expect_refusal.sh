#!/bin/sh
# Runs each program given, on the current (host) network, and passes only if every one refuses
# with exit status 3 before opening a socket (core/network_namespace.hpp). If this shell is
# itself already in a private namespace (the whole suite run under netns-run), the check is
# meaningless and the programs would really run: skip (77).
if [ -z "$(ip -o link show | grep -v ': lo:')" ]; then
  echo "already in a private network namespace: nothing to check"
  exit 77
fi
for program in "$@"; do
  "$program" >/dev/null 2>&1
  status=$?
  if [ "$status" -ne 3 ]; then
    echo "$program exited $status outside a private network namespace, expected 3"
    exit 1
  fi
done
echo "all $# programs refused to run on the host network"
