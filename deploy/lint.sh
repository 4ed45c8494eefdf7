#!/usr/bin/env bash
# clang-tidy over the project's sources with the check set stated in .clang-tidy (bug-prone
# patterns, performance, explicit constructors). Needs a configured ./build (compile_commands.json);
# prints the findings and exits non-zero when there are any. Usage: deploy/lint.sh [FILE...]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/compile_commands.json ] || ./deploy/build.sh
if [ $# -gt 0 ]; then
  files=("$@")
else
  mapfile -t files < <(find core sim storage service server client -name '*.cc' | sort)
fi
clang-tidy -p build --quiet "${files[@]}" 2>/dev/null | tee /tmp/afford-lint.$$ || true
if grep -q 'warning:' /tmp/afford-lint.$$; then
  echo "lint: $(grep -c 'warning:' /tmp/afford-lint.$$) findings"
  rm -f /tmp/afford-lint.$$
  exit 1
fi
rm -f /tmp/afford-lint.$$
echo "lint: no findings in ${#files[@]} files"
