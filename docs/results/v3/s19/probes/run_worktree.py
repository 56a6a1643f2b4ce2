"""Ad-hoc (session 19): run a probe against a git worktree of the repository instead of the editable install:

    python docs/results/v3/s19/probes/run_worktree.py PROBE.py ARGS...   (the worktree at /work/wt)
"""
import runpy, sys
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower() and "editable" not in getattr(f, "__module__", "")]
sys.path.insert(0, "/work/wt")
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
