#!/usr/bin/env bash
# Hostile inputs at full size (issue 17): each case is generated here (no
# committed giants), run with the release `bladec`, and reported with its
# wall time, peak resident memory and exit code. The bound every case must
# meet is 10 s and 1 GB unless the input itself asks for more by size; the
# LSP must answer a request on a 5 MB one-line document in under 1 s.
#
#   bench/hostile.sh            # builds target/release/bladec if needed
#   BLADEC=path/to/bladec bench/hostile.sh   # measures that binary instead
#
# Needs python3 (to generate inputs and drive the language server) and GNU time.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -n "${BLADEC:-}" ]; then
  B="$(realpath "$BLADEC")"
else
  cargo build --release -q -p bladec
  B="$PWD/target/release/bladec"
fi
echo "binary: $B; $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

python3 - "$tmp" <<'EOF'
import json, sys, os
d = sys.argv[1]
w = lambda name, text: open(os.path.join(d, name), "w").write(text)
# A domain and a problem of 10^6 objects, one declared twice.
w("objects-domain.pddl", "(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))\n")
w("objects.pddl", "(define (problem p) (:domain d) (:objects " + " ".join(f"o{i}" for i in range(1_000_000)) + " o17) (:init (p o1)) (:goal (not (p o1))))\n")
# 300,000 predicates on one line (each one unused: 300,000 warnings).
w("one-line.pddl", "(define (domain d) (:predicates " + " ".join(f"(p{i} ?x)" for i in range(300_000)) + "))")
# 20,000 warnings on 20,000 lines, rendered for people.
w("warnings.pddl", "(define (domain d) (:predicates\n" + "\n".join(f"  (p{i} ?x)" for i in range(20_000)) + "))\n")
# 100,000 unclosed parentheses on one line.
w("parens.pddl", "(" * 100_000)
# A proprioception stream of 5,000 grasp-move-place cycles and its reference.
rows, prims, t = ["t,gripper_width,contact,support"], [], 0
for c in range(5_000):
    for width, contact in [(0.08, ""), (0.02, "block"), (0.02, "block"), (0.08, "")]:
        rows.append(f"{t},{width},{contact},table"); t += 1
w("stream.csv", "\n".join(rows) + "\n")
w("long-demo.json", json.dumps({"id": "long", "frames": 1_000_000, "objects": {"led": "item"}, "segments": [{"behavior": "turn-on-led", "args": ["led"], "start": 0, "end": 999_999}]}))
w("huge-frames.json", json.dumps({"id": "huge", "frames": 10_000_000, "objects": {"led": "item"}, "segments": [{"behavior": "turn-on-led", "args": ["led"], "start": 0, "end": 9_999_999}]}))
# A 5 MB one-line problem for the language server.
n = 270_000
w("lsp-domain.bpddl", "(define (domain long) (:predicates (p ?x)) (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))\n")
w("lsp-long.bpddl", "(define (problem long) (:domain long) (:objects " + " ".join(f"o{i}" for i in range(n)) + ") (:init " + " ".join(f"(p o{i})" for i in range(n)) + ") (:goal (not (p o0))))")
EOF
export B
# The reference needs bladec's own segmentation of the stream.
python3 - "$tmp" <<'EOF'
import json, subprocess, sys, os
d = sys.argv[1]
seg = json.loads(subprocess.run([os.environ["B"], "segment", os.path.join(d, "stream.csv")], capture_output=True, text=True, check=True).stdout)
prims = seg["primitives"]
ref = [p for i, p in enumerate(prims) if i % 50 != 7]
json.dump({"id": "ref", "frames": seg["frames"], "segments": [], "primitives": ref}, open(os.path.join(d, "reference.json"), "w"))
print(f"stream: {len(prims)} primitives segmented, reference {len(ref)}", file=sys.stderr)
EOF
mkfifo "$tmp/fifo.jsonl"

printf '| case | wall s | peak RSS MB | exit |\n|---|---:|---:|---:|\n'
run() {
  local name="$1"; shift
  set +e
  /usr/bin/time -o "$tmp/time" -f '%e %M' "$@" >/dev/null 2>"$tmp/err"
  local rc=$?
  set -e
  local secs kb
  read -r secs kb < <(tail -1 "$tmp/time")
  printf '| %s | %s | %s | %s |\n' "$name" "$secs" "$(awk "BEGIN { printf \"%.1f\", $kb / 1024 }")" "$rc"
}
run "check: 10^6 objects, one twice" "$B" check --format json "$tmp/objects-domain.pddl" "$tmp/objects.pddl"
run "check --format json: 300k predicates on one line" "$B" check --format json "$tmp/one-line.pddl"
run "check (human): 300k warnings on one line" "$B" check --color never "$tmp/one-line.pddl"
run "check (human): 20k warnings" "$B" check --color never "$tmp/warnings.pddl"
run "check: 100k unclosed ( on one line" "$B" check --color never "$tmp/parens.pddl"
run "segment --reference: 20k primitives" "$B" segment "$tmp/stream.csv" --reference "$tmp/reference.json"
run "annotate --per-frame: 10^6 frames" "$B" annotate domains/calvin/domain.bpddl "$tmp/long-demo.json" --per-frame -o "$tmp/labels.jsonl"
run "verify: 10^7 frames (refused)" "$B" verify domains/calvin/domain.bpddl "$tmp/huge-frames.json"
run "check /dev/zero (refused)" "$B" check /dev/zero
run "verify a FIFO (refused)" "$B" verify domains/calvin/domain.bpddl "$tmp/fifo.jsonl"
run "lsp: Content-Length 10^11" sh -c "printf 'Content-Length: 100000000000\r\n\r\n' | $B lsp"

# The language server on a 5 MB one-line document: time from a request to its answer.
python3 - "$tmp" "$B" <<'EOF'
import json, subprocess, sys, time, os
d, b = sys.argv[1], sys.argv[2]
p = subprocess.Popen([b, "lsp"], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
def send(m):
    body = json.dumps(m).encode(); p.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body); p.stdin.flush()
arrived = [0.0]
def recv():
    # The answer's time is when its last byte has arrived; parsing it here,
    # in Python, is the client's cost, not the server's.
    n = None
    while True:
        line = p.stdout.readline().strip()
        if not line: break
        if line.lower().startswith(b"content-length:"): n = int(line.split(b":")[1])
    body = p.stdout.read(n)
    arrived[0] = time.time()
    return json.loads(body)
def until(pred):
    while True:
        m = recv()
        if pred(m): return m
uri = lambda n: "file://" + os.path.join(d, n)
send({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"processId": None, "capabilities": {}}}); until(lambda m: m.get("id") == 1)
send({"jsonrpc": "2.0", "method": "initialized", "params": {}})
for name in ["lsp-domain.bpddl", "lsp-long.bpddl"]:
    text = open(os.path.join(d, name)).read()
    t0 = time.time()
    send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {"uri": uri(name), "languageId": "bpddl", "version": 1, "text": text}}})
    until(lambda m: m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri(name))
    opened = arrived[0] - t0
size = len(text)
rows = []
for i, (method, params) in enumerate([
    ("textDocument/hover", {"textDocument": {"uri": uri("lsp-long.bpddl")}, "position": {"line": 0, "character": size - 30}}),
    ("textDocument/semanticTokens/full", {"textDocument": {"uri": uri("lsp-long.bpddl")}}),
    ("textDocument/definition", {"textDocument": {"uri": uri("lsp-long.bpddl")}, "position": {"line": 0, "character": size - 30}}),
    ("textDocument/documentSymbol", {"textDocument": {"uri": uri("lsp-long.bpddl")}}),
]):
    t0 = time.time(); send({"jsonrpc": "2.0", "id": 10 + i, "method": method, "params": params}); until(lambda m: m.get("id") == 10 + i)
    rows.append((method, arrived[0] - t0))
t0 = time.time()
send({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {"textDocument": {"uri": uri("lsp-long.bpddl"), "version": 2}, "contentChanges": [{"range": {"start": {"line": 0, "character": size - 25}, "end": {"line": 0, "character": size - 25}}, "text": " "}]}})
until(lambda m: m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri("lsp-long.bpddl"))
rows.append(("didChange -> publishDiagnostics", arrived[0] - t0))
send({"jsonrpc": "2.0", "id": 99, "method": "shutdown"}); until(lambda m: m.get("id") == 99)
send({"jsonrpc": "2.0", "method": "exit"}); p.wait()
print(f"\nLSP on a {size / 1e6:.1f} MB one-line problem (didOpen to its diagnostics {opened:.2f} s):\n")
print("| request | seconds |\n|---|---:|")
for m, s in rows:
    print(f"| {m} | {s:.3f} |")
EOF
