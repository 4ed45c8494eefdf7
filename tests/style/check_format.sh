#!/usr/bin/env bash
# The house format (.clang-format at the root) holds for every C++ file of the project: prints
# the files that clang-format would change and fails if there are any. Fix with
#   clang-format -i $(git ls-files '*.cc' '*.h')
set -euo pipefail
cd "$(dirname "$0")/../.."
CLANG_FORMAT="${CLANG_FORMAT:-clang-format}"
mapfile -t files < <(find core sim storage service server client bench tests proto \
  \( -name '*.cc' -o -name '*.h' \) -not -path '*/build/*' | sort)
unformatted=()
for f in "${files[@]}"; do
  if ! "$CLANG_FORMAT" --dry-run --Werror "$f" >/dev/null 2>&1; then unformatted+=("$f"); fi
done
if [ ${#unformatted[@]} -gt 0 ]; then
  echo "not formatted (${#unformatted[@]} of ${#files[@]} files):"
  printf '  %s\n' "${unformatted[@]}"
  exit 1
fi
echo "all ${#files[@]} C++ files formatted"
