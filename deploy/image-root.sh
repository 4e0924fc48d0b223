#!/usr/bin/env bash
# The root file system of the affcore image (deploy/Containerfile copies it
# into an empty image): the binary with its debug information stripped, the
# four libraries it links (read from ldd, copied from this machine's Debian
# packages), scenarios/ and config/, a passwd and group naming the user the
# image runs as (affcore, 65532), /tmp and /runs for outputs, and a list of
# the Debian packages the libraries came from with their copyright files.
# No shell, no package manager, no base image.
#
#   deploy/image-root.sh [AFFCORE-BINARY] [OUT]
#       # default target/release/affcore into target/image-root
set -euo pipefail
cd "$(dirname "$0")/.."
binary=${1:-target/release/affcore}
root=${2:-target/image-root}
if [ ! -x "$binary" ]; then
  echo "image-root: $binary: no such executable (cargo build --release --locked --bin affcore)" >&2
  exit 66 # EX_NOINPUT
fi
uid=65532

rm -rf "$root"
mkdir -p "$root/usr/local/bin" "$root/opt/affcore" "$root/etc" \
  "$root/usr/share/doc/affcore" "$root/tmp" "$root/runs"
chmod 1777 "$root/tmp" "$root/runs"
strip -o "$root/usr/local/bin/affcore" "$binary"
cp -r scenarios config "$root/opt/affcore/"

libraries=$(ldd "$binary" | grep -o '/[^ ]*')
packages=()
for lib in $libraries; do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
  package=$(dpkg -S "$lib" 2>/dev/null || dpkg -S "$(readlink -f "$lib")")
  packages+=("${package%%:*}")
done
mapfile -t packages < <(printf '%s\n' "${packages[@]}" | sort -u)
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Package} ${Version}\n' "$package"
  name=${package%%:*}
  if [ -f "/usr/share/doc/$name/copyright" ]; then
    mkdir -p "$root/usr/share/doc/$name"
    cp "/usr/share/doc/$name/copyright" "$root/usr/share/doc/$name/"
  fi
done >"$root/usr/share/doc/affcore/debian-packages.txt"

cat >"$root/etc/passwd" <<EOF
root:x:0:0:root:/root:/usr/sbin/nologin
affcore:x:$uid:$uid:affcore:/tmp:/usr/sbin/nologin
EOF
cat >"$root/etc/group" <<EOF
root:x:0:
affcore:x:$uid:
EOF
echo "image-root: $root: $(find "$root" -type f | wc -l) files, $(du -sh "$root" | cut -f1)"
