"""Ad-hoc (session 28): copies of kernels/finger_contact.py compiled with other CPU compiler flags (Warp's
``cpu_compiler_flags`` module option), for ``kernel_interleaved.py``; and fc_push.py, where the fast finger kernel
passes the sample's object-frame point to the entry test instead of recomputing it (``finger_push``).

    python docs/results/v3/s28/probes/flag_variants.py /tmp/fc
    python docs/results/v3/s28/probes/kernel_interleaved.py /tmp/fc/fc_copy.py /tmp/fc/fc_a.py /tmp/fc/fc_b.py /tmp/fc/fc_c.py
    python docs/results/v3/s28/probes/kernel_interleaved.py /tmp/fc/fc_copy.py /tmp/fc/fc_push.py
"""
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[5] / "kernels" / "finger_contact.py"
WARP = ("-march=native -mllvm=-inline-threshold=9000 -mllvm=-inline-cold-callsite-threshold=3000 "
        "-mllvm=-slp-recursion-max-depth=4 -mllvm=-undef-reg-clearance=4294967295")  # Warp 1.20's default
FLAGS = {"a": "-march=native",  # LLVM's own inlining and vectorising defaults
         "b": WARP + " -fno-slp-vectorize",
         "c": WARP + " -fno-vectorize -fno-slp-vectorize"}

out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
src = SRC.read_text()
(out / "fc_copy.py").write_text(src)
for name, flags in FLAGS.items():
    (out / f"fc_{name}.py").write_text(src.replace(
        "import warp as wp\n", f"import warp as wp\nwp.set_module_options({{'cpu_compiler_flags': {flags!r}}})\n", 1))
start, end = src.index("@wp.func\ndef finger_push("), src.index("@wp.func\ndef finger_sample_depth(")
at = src[start:end].replace("def finger_push(X: wp.transform, q: wp.vec3,", "def finger_push_at(X: wp.transform, q_obj: wp.vec3,")
at = at.replace("    q_obj = wp.transform_point(wp.transform_inverse(X), q)\n", "")
push = src[:end] + at + src[end:]
call = "                                            depth, n, n0, p0 = finger_push(\n                                                X, q, d, grad,"
assert call in push
push = push.replace(call, "                                            depth, n, n0, p0 = finger_push_at(\n"
                          "                                                X, wp.transform_point(X_inv, q), d, grad,")
(out / "fc_push.py").write_text(push)
print("wrote", sorted(p.name for p in out.glob("fc_*.py")))
