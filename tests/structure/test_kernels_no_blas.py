"""No compiled kernel calls BLAS or LAPACK (np.dot, @, np.linalg ...).

sttlog/jit.py loads cached kernels with scipy hidden, so numba's numpy overloads find no
BLAS in that process (numba.np.arraymath checks once, by importing scipy.linalg); a kernel
that needs BLAS would then be compiled against numba's fallbacks or fail. The kernels are
loops over arrays; this keeps them so.
"""

from __future__ import annotations

import ast
from pathlib import Path

import sttlog

BLAS = {"dot", "vdot", "inner", "matmul", "linalg", "cov", "corrcoef", "kron", "trace"}


def test_no_kernel_calls_blas():
    found = []
    for path in Path(sttlog.__file__).parent.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            if not any("njit" in ast.unparse(d) for d in fn.decorator_list):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
                    found.append(f"{path.name}:{fn.name}: @")
                elif isinstance(node, ast.Attribute) and node.attr in BLAS:
                    found.append(f"{path.name}:{fn.name}: .{node.attr}")
    assert len(list(Path(sttlog.__file__).parent.rglob("*.py"))) > 50
    assert found == []
