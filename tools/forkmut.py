"""tools/forkmut.py DIR SRC[,SRC...] OUT.jsonl [--ids 1,2,5] [--timeout S] -- PYTEST ARGS...

The mutation runner of docs/testing.md when ``mutmut run`` (mutmut 2.5) stops with its internal error
("Attribute Mutant.line is required"): DIR is a copy of the working tree as ``make mutate`` makes it (never
the checkout: the sources are edited in place), OUT.jsonl one line per mutant (id, line, status, diff); a run
resumes where OUT.jsonl stops.

Every mutant of mutmut 2's own generator (mutmut.list_mutations / mutmut.mutate, all mutation types, the
same set `mutmut run` makes) applied one at a time to the copy in DIR, each tested by pytest.main(ARGS) in a
child forked from a parent that has pre-imported the third-party libraries only (never boresight or the
tests: the child imports those fresh from the mutated source). Killed = pytest exit code != 0 (as the
Makefile's MUTATE_PYTEST wrapper). The source is restored after each mutant (and checked at the end).
"""
import difflib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[v] = "1"
os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
sys.dont_write_bytecode = True
# a run stopped with kill (SIGTERM) unwinds, so the ``finally`` below restores the mutated source: without
# this the copy kept the mutant, and the next run took it for the original
signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))

argv = sys.argv[1:]
sep = argv.index("--")
opts, pyargs = argv[:sep], argv[sep + 1:]
d, srcs, out = opts[0], opts[1].split(","), opts[2]
only = None
timeout_opt = float(opts[opts.index("--timeout") + 1]) if "--timeout" in opts else None
if "--ids" in opts:
    only = {int(x) for x in opts[opts.index("--ids") + 1].split(",")}
os.chdir(d)
MODS = os.path.join(tempfile.gettempdir(), f"forkmut-mods-{os.getpid()}.json")
CHILD_LOG = os.path.join(tempfile.gettempdir(), f"forkmut-child-{os.getpid()}.log")
sys.path.insert(0, d)

# third-party modules the tests import: found by a throw-away baseline run in a separate process
probe = subprocess.run([sys.executable, "-c", """
import sys, pytest, json
rc = pytest.main(sys.argv[2:])
mods = sorted(sys.modules)
mods = [m for m in mods if m.split('.')[0] not in ('boresight', 'conftest', '__main__', 'tests')
        and not m.split('.')[0].startswith('test_') and 'pyplot' not in m and 'backends' not in m
        and not str(getattr(sys.modules[m], '__file__', None) or '').startswith(__import__('os').getcwd())]
open(sys.argv[1], 'w').write(json.dumps(mods))
sys.exit(rc)
""", MODS, "-q", "-p", "no:cacheprovider", *pyargs], capture_output=True, text=True)
if probe.returncode != 0:
    sys.exit("baseline fails:\n" + probe.stdout[-3000:])
t0 = time.time()
import importlib  # noqa: E402

n_pre = 0
for m in json.load(open(MODS)):
    try:
        importlib.import_module(m)
        n_pre += 1
    except Exception:
        pass
assert not any(m.split(".")[0] == "boresight" for m in sys.modules), "boresight pre-imported"
import pytest  # noqa: E402,F401
from mutmut import ALL, Context, list_mutations, mutate  # noqa: E402

print(f"pre-imported {n_pre} modules in {time.time() - t0:.1f} s", flush=True)


def run_child(timeout):
    t = time.time()
    pid = os.fork()
    if pid == 0:
        os.setpgid(0, 0)
        fd = os.open(CHILD_LOG, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        try:
            import pytest as _p
            rc = _p.main(["-x", "-q", "-p", "no:cacheprovider", *pyargs])
        except BaseException:
            rc = 99
        os._exit(1 if rc else 0)
    while True:
        r, status = os.waitpid(pid, os.WNOHANG)
        if r:
            return os.waitstatus_to_exitcode(status), time.time() - t
        if time.time() - t > timeout:
            os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "timeout", time.time() - t
        time.sleep(0.02)


rc, base = run_child(600)
if rc != 0:
    sys.exit(f"forked baseline fails rc={rc}")
print(f"baseline {base:.1f} s", flush=True)
timeout = timeout_opt or max(10 * base, 30)

mutants = []
originals = {}
for src in srcs:
    source = open(src).read()
    originals[src] = source
    ctx = Context(source=source, filename=src, mutation_id=ALL)
    for mid in list_mutations(ctx):
        mutants.append((src, mid))
print(f"{len(mutants)} mutants", flush=True)

done = set()
if os.path.exists(out):
    done = {json.loads(line)["id"] for line in open(out)}
with open(out, "a") as f:
    for k, (src, mid) in enumerate(mutants, 1):
        if k in done or (only and k not in only):
            continue
        ctx = Context(source=originals[src], filename=src, mutation_id=mid)
        mutated, n = mutate(ctx)
        diff = "".join(difflib.unified_diff(originals[src].splitlines(True), mutated.splitlines(True), n=0))
        diff = "\n".join(x for x in diff.splitlines() if not x.startswith(("---", "+++")))
        try:
            with open(src, "w") as g:
                g.write(mutated)
            rc, dt = run_child(timeout) if n else ("notapplied", 0)
        finally:
            with open(src, "w") as g:
                g.write(originals[src])
        status = "killed" if rc not in (0, "timeout", "notapplied") else {0: "survived"}.get(rc, rc)
        f.write(json.dumps({"id": k, "file": src, "line": mid.line_number + 1, "status": status, "rc": rc,
                            "t": round(dt, 1), "diff": diff}) + "\n")
        f.flush()
        print(k, status, f"{dt:.1f}s", flush=True)
for src, s in originals.items():
    assert open(src).read() == s, f"{src} not restored"
print("done, sources restored", flush=True)
