#!/bin/bash
set -u
echo "start: $(date -u)"; s=$(date +%s)
git clone -q /work/main /tmp/qr && cd /tmp/qr && git log --oneline -1 && make reproduce
rc=$?
e=$(date +%s)
echo "end: $(date -u); exit $rc; wall_s $((e-s)); load: $(cat /proc/loadavg)"
