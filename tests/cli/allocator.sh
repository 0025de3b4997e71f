#!/usr/bin/env bash
# cli.allocator: the flowscene executable allocates with jemalloc and asks it for
# transparent huge pages (core/util/allocator_config.cpp). A change of link order
# that let glibc's malloc win, or a lost malloc_conf, would cost 20-35 % of a
# trace-volume render without any other test noticing.
# Usage: allocator.sh FLOWSCENE
set -eu
flowscene=$1
# jemalloc prints its settings at exit when asked; glibc's malloc ignores MALLOC_CONF.
stats=$(MALLOC_CONF=stats_print:true "$flowscene" --help 2>&1 >/dev/null || true)
if ! printf '%s\n' "$stats" | grep -q 'jemalloc statistics'; then
  echo "FAIL: flowscene does not allocate with jemalloc (no statistics printed)"
  exit 1
fi
# Where the kernel has no transparent huge pages jemalloc says so; that is the
# machine, not flowscene.
thp=/sys/kernel/mm/transparent_hugepage/enabled
if [ ! -r "$thp" ] || grep -q '\[never\]' "$thp"; then
  if printf '%s\n' "$stats" | grep -q 'opt.thp: "not supported"'; then
    echo "jemalloc; this kernel offers no transparent huge pages"
    exit 0
  fi
fi
if ! printf '%s\n' "$stats" | grep -q 'opt.thp: "always"'; then
  echo "FAIL: jemalloc runs without thp:always; its settings were:"
  printf '%s\n' "$stats" | grep 'opt\.' | head -40
  exit 1
fi
echo "jemalloc with thp:always"
