"""C of the J·x = b solve that runs between the two halves of a square impedance law.

Gaussian elimination with partial pivoting, unrolled for the fixed n over scalar locals,
planned at generation time on J's structure (which entries are exactly zero or constant
whatever q): a row takes part in the pivot choice and the elimination of a column only
where its entry can be nonzero, and the columns are eliminated in the order that needs
the fewest operations. Row exchanges are exact arithmetic blends (x·1 + y·0) on one
floating-point comparison, so there is no data-dependent branch and the run time does not
depend on the data. Results equal those of dense partial pivoting on the same column
order: a skipped operation is one whose operand is an exact zero.
"""

import re

from ..law.lu_plan import plan

__all__ = ["c_kernel"]


def c_kernel(P, n, threshold, pattern, real, notes=None, threshold_note=None):
    """Lines of ``static int <P>_lu_solve<n>(const T *J, const T *b, T *x)``: J
    column-major n×n, b (n); returns 1 and x = J⁻¹·b when the Hadamard ratio
    |det J| / Π_j ‖J_j‖ is at least ``threshold``, else 0 and x = 0. ``real``: the
    :class:`impgen.codegen.real.Real` of the numbers, T its C type. ``notes``:
    {(row, column) of J: text} of constant entries, ``threshold_note`` the threshold's
    (codegen.provenance), written as comments."""
    notes = notes or {}
    T, zero, one = real.type, real.zero, real.one

    def lit(value):  # a literal, unparenthesised (it stands alone after "=" or ">=")
        text = real.literal(value)
        return text[1:-1] if text.startswith("(") else text

    fabs, fmax = real.call("fabs", P), real.call("fmax", P)
    cols = plan(pattern)
    # cell (r, k): original row r, kernel column k (J column cols[k]); column n is b
    def known(r, k):
        return None if k == n else pattern[r][cols[k]]
    value = {}  # (r, k) -> C expression of a cell that is not an exact zero
    decl = []
    for r in range(n):
        row, said = [], []
        for k in range(n + 1):
            c = known(r, k)
            if c == 0.0:
                continue
            value[(r, k)] = f"a{r}_{k}"
            src = f"b[{r}]" if k == n else (f"J[{r + n * cols[k]}]" if c is None else lit(c))
            row.append(f"a{r}_{k} = {src}")
            if k < n and c is not None and (r, cols[k]) in notes:
                said.append(f"a{r}_{k}: {notes[(r, cols[k])]}")
        decl.append(", ".join(row) + ";" + (f"  /* {'; '.join(said)} */" if said else ""))
    out = [
        f"/* Solves J.x = b for the {n}x{n} J (column-major) by Gaussian elimination with",
        " * partial pivoting. Returns 1 (and x) when |det J| / prod_j ||J_j|| >=",
        f" * {threshold!r} (J regular), else 0 and x = 0. Straight-line code over locals,",
        " * planned on the structure of J: entries that are zero for every q take no part,",
        f" * and the columns go in the order {', '.join(map(str, cols))}. Row exchanges are",
        " * exact arithmetic blends on one comparison; the only branch is the final test. */",
        f"static int {P}_lu_solve{n}(const {T} *J, const {T} *b, {T} *x) {{",
    ]
    head = len(out)
    out += [f"  {T} {d}" for d in decl]
    for k in range(n):
        terms = [f"{value[(r, k)]} * {value[(r, k)]}" for r in range(n) if (r, k) in value]
        out.append(f"  colsq *= {' + '.join(terms) if terms else zero};")
    slot = list(range(n))  # slot -> original row whose cells it holds

    def cell(s, k):
        return value.get((slot[s], k))

    def define(s, k):  # a cell that was an exact zero becomes a variable
        key = (slot[s], k)
        if key not in value:
            value[key] = f"a{key[0]}_{key[1]}"
            out.append(f"  {T} {value[key]} = {zero};")
        return value[key]

    def blend(p, q):  # p·c + q·d with exact zeros left out (zero when both are)
        terms = [f"{x} * {w}" for x, w in ((p, "c"), (q, "d")) if x is not None]
        return " + ".join(terms) if terms else zero

    for k in range(n):
        rows = [s for s in range(k, n) if cell(s, k) is not None]
        if not rows:  # structurally singular: det stays 0, the final test returns 0
            out.append(f"  det = {zero};")
            break
        f = rows[0]
        slot[k], slot[f] = slot[f], slot[k]
        rows = [k] + rows[1:]  # the slot left at f had a zero here
        if len(rows) > 1:
            out.append(f"  m = {fabs}({cell(k, k)});")
        for s in rows[1:]:
            out += [f"  t = {fabs}({cell(s, k)});", f"  c = ({T})(t > m);", f"  d = {one} - c;"]
            for j in range(k, n + 1):
                a_k, a_s = cell(k, j), cell(s, j)
                if a_k is None and a_s is None:
                    continue
                new_k, new_s = blend(a_s, a_k), blend(a_k, a_s)
                out += [f"  u = {new_k};", f"  {define(s, j)} = {new_s};",
                        f"  {define(k, j)} = u;"]
            out.append(f"  m = {fmax}(t, m);")
        out += [f"  det *= {cell(k, k)};", f"  inv[{k}] = {one} / {cell(k, k)};"]
        right = [j for j in range(k + 1, n + 1) if cell(k, j) is not None]
        for s in rows[1:]:
            out.append(f"  l = {cell(s, k)} * inv[{k}];")
            out += [f"  {define(s, j)} -= l * {cell(k, j)};" for j in right]
    said = f"  /* the square of {threshold_note} */" if threshold_note else ""
    out += [f"  if (!(det != {zero} && det * det >= {lit(threshold * threshold)} * colsq)) {{{said}",
            "    int i;",
            f"    for (i = 0; i < {n}; ++i) x[i] = {zero};",
            "    return 0;",
            "  }"]
    for k in reversed(range(n)):
        terms = "".join(f" - {cell(k, j)} * x[{cols[j]}]" for j in range(k + 1, n)
                        if cell(k, j) is not None)
        rhs = cell(k, n) or zero
        out.append(f"  x[{cols[k]}] = ({rhs}{terms}) * inv[{k}];")
    out += ["  return 1;", "}"]
    body = re.sub(r"/\*.*?\*/", "", "\n".join(out), flags=re.S)  # the code, not comments
    scratch = "".join(f", {v}" for v in "mtulcd" if re.search(rf"\b{v}\b", body))
    out.insert(head, f"  {T} det = {one}, colsq = {one}, inv[{n}]{scratch};")
    return out
