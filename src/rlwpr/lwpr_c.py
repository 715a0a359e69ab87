"""Model files of the reference LWPR C library (Klanke, Vijayakumar & Schaal).

Reads the library's binary format (``lwpr_write_binary``, also gzip-compressed)
and its XML format (``lwpr_write_xml``) into an :class:`rlwpr.LWPR`, and writes
both from one, so a model can move between a C/C++ controller and Python in
either direction. The fields of both formats are documented in
``docs/formats.md``; this module is the only place that knows them.

The way in and out is a neutral record, :class:`CModel`, that holds exactly what
the C library's model struct holds (matrices as mathematical matrices, projection
directions as rows), so the byte layout (:func:`parse_binary`,
:func:`format_binary`), the XML text (:func:`parse_xml`, :func:`format_xml`) and
the mapping onto rlwpr's flat state (:func:`to_lwpr`, :func:`from_lwpr`) are
separate steps.

Safety: a file is memory-mapped, never read whole up front; every count and size
it declares is checked against the bytes that are actually left before anything
is allocated; gzip input is inflated in chunks up to a bound only; XML is fed to
expat in chunks with any DOCTYPE (and so any entity declaration) refused, any
element the format does not have where it appears refused as it opens, and the
tree's memory counted against the budget as it is built; the memory the
resulting model needs (from the declared sizes alone, before the XML defaults
are made) is checked against a budget proportional to the file size, or
``max_bytes``. A truncated, foreign or inconsistent file
raises ``ValueError`` naming the problem (and where it is).

What the C formats cannot hold: rlwpr's own options (``w_cutoff`` other than the
C library's fixed 0.001, the papers' ``prune_rule="narrower"``, ``max_rfs``,
``add_projections=False``, ``lookup="neighbours"``) and RFWR / RLWPR models —
saving such a model in a C format raises ``ValueError``. What rlwpr does not keep:
the model-wide input mean and variance and each RF's last projections ``s`` (the
C library keeps them for information; neither its learning nor its prediction
reads them). A model read from a C file carries them along unchanged and writes
them back as long as it has not learned since; otherwise zeros are written.
The per-RF count ``n_seen`` of rlwpr is not in the C formats and restarts at 0.
"""

from __future__ import annotations

import contextlib
import copy
import mmap
import os
import struct
import warnings
import zlib
from dataclasses import dataclass, field
from typing import Any
from xml.parsers import expat

import numpy as np

from . import _layout as L
from ._files import atomic_write, check_max_bytes, open_regular
from .network import NETWORK_CLASSES

BINARY_MAGIC = b"LWPR"
BINARY_END = b"RPWL"
BINARY_SUB = b"SUBM"
BINARY_RF = b"[RF]"
BINARY_VERSION = -1  # LWPR_BINIO_VERSION of the library
GZIP_MAGIC = b"\x1f\x8b"

#: The C library's hard-wired update cut-off on the activation w.
C_UPDATE_CUTOFF = 0.001
#: rlwpr's name of the C library's prune rule (lwpr.md §4, after the loop).
C_PRUNE_RULE = "wider"

_KERNEL_NAMES = {0: "gaussian", 1: "bisquare"}
_KERNEL_XML = {0: "Gaussian", 1: "BiSquare"}
_INT32 = (-(2 ** 31), 2 ** 31 - 1)
_MiB = 1 << 20

#: Bounds on what a file may make the reader allocate (unless the caller gives max_bytes):
#: a gzip file decompresses to at most max(floor, ratio × its size) (the C library's files
#: compress 7-9×); parsing and the loaded model's state arrays may need at most
#: max(floor, ratio × the file size).
GZIP_FLOOR, GZIP_RATIO = 64 * _MiB, 16
MODEL_FLOOR, MODEL_RATIO = 256 * _MiB, 16

#: Per-RF fields, in the order of the binary format, with their shapes:
#: "nn" n×n matrix, "nR" n×R (projections; stored here as R×n rows), "n", "R" vectors,
#: "1" double, "i" int.
RF_FIELDS: tuple[tuple[str, str], ...] = (
    ("D", "nn"), ("M", "nn"), ("alpha", "nn"), ("beta0", "1"), ("beta", "R"), ("c", "n"),
    ("SXresYres", "nR"), ("SSs2", "R"), ("SSYres", "R"), ("SSXres", "nR"), ("U", "nR"),
    ("P", "nR"), ("H", "R"), ("r", "R"), ("h", "nn"), ("b", "nn"), ("sum_w", "R"),
    ("sum_e_cv2", "R"), ("sum_e2", "1"), ("SSp", "1"), ("n_data", "R"), ("trustworthy", "i"),
    ("lambda", "R"), ("mean_x", "n"), ("var_x", "n"), ("w", "1"), ("s", "R"),
)
#: Model-level fields after n_data, in the order of the binary format.
MODEL_FIELDS: tuple[tuple[str, str], ...] = (
    ("mean_x", "n"), ("var_x", "n"), ("diag_only", "i"), ("update_D", "i"), ("meta", "i"),
    ("meta_rate", "1"), ("penalty", "1"), ("init_alpha", "nn"), ("norm_in", "n"),
    ("norm_out", "o"), ("init_D", "nn"), ("init_M", "nn"), ("w_gen", "1"), ("w_prune", "1"),
    ("init_lambda", "1"), ("final_lambda", "1"), ("tau_lambda", "1"), ("init_S2", "1"),
    ("add_threshold", "1"),
)


@dataclass
class CSubModel:
    """One output dimension: its pruning count and receptive fields (dicts of RF_FIELDS)."""

    n_pruned: int
    rfs: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class CModel:
    """What the C library's ``LWPR_Model`` holds, with matrices as mathematical matrices.

    ``fields`` holds MODEL_FIELDS (n×n arrays for "nn", 1-d arrays, floats, ints);
    RF matrices "nR" (U, P, SXresYres, SSXres) are R×n: row i is projection i.
    """

    n_in: int
    n_out: int
    kernel: int
    name: str | None
    n_data: int
    fields: dict[str, Any]
    subs: list[CSubModel]


# ============================================================================ sizes
def _count(kind: str, n: int, R: int, n_out: int) -> int:
    return {"nn": n * n, "nR": n * R, "n": n, "R": R, "o": n_out, "1": 1, "i": 1}[kind]


def _rf_bytes(n: int, R: int) -> int:
    """Bytes of one RF record of the binary format (tag, nReg, fields)."""
    return 8 + sum(4 if k == "i" else 8 * _count(k, n, R, 0) for _, k in RF_FIELDS)


def _header_bytes(n: int, n_out: int, name_len: int) -> int:
    """Bytes from the magic up to the first SUBM tag."""
    fixed = 4 + 4 * 4 + 4 + name_len + 4
    return fixed + sum(4 if k == "i" else 8 * _count(k, n, 0, n_out) for _, k in MODEL_FIELDS)


def _capacity_for(count: int) -> int:
    cap = 16
    while count >= cap:
        cap *= 2
    return cap


def _size(nbytes: int) -> str:
    return f"{nbytes / _MiB:.0f} MiB" if nbytes >= 10 * _MiB else f"{nbytes} bytes"


def default_budget(file_bytes: int) -> int:
    """Most bytes loading a C file of ``file_bytes`` bytes may allocate (decompressed text,
    the parsed record, the model) unless the caller gives ``max_bytes``."""
    return max(MODEL_FLOOR, MODEL_RATIO * file_bytes)


def check_model_budget(n: int, n_out: int, max_rfs: int, file_bytes: int,
                       budget: int | None = None) -> None:
    """Refuse a file whose model would need far more memory than the file's size suggests
    (or than ``budget`` bytes, when given)."""
    lay = L.make_layout(n, n_out, 0, L.LM_PLS)
    need = 8 * n_out * _capacity_for(max_rfs) * int(lay[L.L_STRIDE] + lay[L.L_GW])
    if budget is None:
        budget = default_budget(file_bytes)
    if need > budget:
        raise ValueError(
            f"LWPR C model file declares a model ({n} inputs, {n_out} outputs, up to {max_rfs} "
            f"RFs per output) that would need {_size(need)}, more than "
            f"{_size(budget)} allowed for a file of {file_bytes} bytes (pass "
            f"max_bytes= to allow more)")


# ============================================================================ binary
class _Cursor:
    """Bounds-checked reading of little-endian ints and doubles from a byte buffer."""

    def __init__(self, buf: bytes) -> None:
        self.buf = buf
        self.pos = 0

    @property
    def left(self) -> int:
        return len(self.buf) - self.pos

    def need(self, nbytes: int, what: str) -> None:
        if nbytes > self.left:
            raise ValueError(f"truncated LWPR C binary file: {what} needs {nbytes} bytes at "
                             f"offset {self.pos}, only {self.left} left")

    def raw(self, nbytes: int, what: str) -> bytes:
        self.need(nbytes, what)
        b = self.buf[self.pos:self.pos + nbytes]
        self.pos += nbytes
        return b

    def tag(self, expected: bytes, what: str) -> None:
        got = self.raw(len(expected), what)
        if got != expected:
            raise ValueError(f"corrupt LWPR C binary file: expected {expected!r} ({what}) at "
                             f"offset {self.pos - len(expected)}, found {got!r}")

    def int(self, what: str) -> int:
        return struct.unpack("<i", self.raw(4, what))[0]

    def doubles(self, count: int, what: str) -> np.ndarray:
        self.need(8 * count, what)
        a = np.frombuffer(self.buf, dtype="<f8", count=count, offset=self.pos).astype(np.float64)
        self.pos += 8 * count
        return a


def _read_value(cur: _Cursor, kind: str, n: int, R: int, n_out: int, what: str) -> Any:
    if kind == "i":
        return cur.int(what)
    a = cur.doubles(_count(kind, n, R, n_out), what)
    if kind == "1":
        return float(a[0])
    if kind == "nn":  # column-major in the file
        return a.reshape(n, n).T.copy()
    if kind == "nR":  # R columns of n: column i is projection i
        return a.reshape(R, n)
    return a


#: Estimated bytes of Python objects (a dict, its arrays) per parsed RF, beyond its numbers.
_RF_PY_COST = 5000


def parse_binary(buf: Any, budget: int | None = None) -> CModel:
    """Parse the bytes (any buffer: bytes, mmap) of a file written by ``lwpr_write_binary``.

    budget: most bytes the parsed record may take (default from the size of ``buf``)."""
    if budget is None:
        budget = default_budget(len(buf))
    cur = _Cursor(buf)
    if buf[:4] != BINARY_MAGIC:
        raise ValueError(f"not an LWPR C binary file (starts with {buf[:4]!r}, not b'LWPR')")
    cur.pos = 4
    version = cur.int("format version")
    if version != BINARY_VERSION:
        raise ValueError(f"LWPR C binary file has format version {version}; only version "
                         f"{BINARY_VERSION} (the library's) is known")
    n = cur.int("nIn")
    n_out = cur.int("nOut")
    swapped = [struct.unpack(">i", struct.pack("<i", v))[0] for v in (n, n_out)]
    if all(0 < v < 65536 for v in swapped) and not (0 < n < 65536 and 0 < n_out < 65536):
        raise ValueError(f"LWPR C binary file looks big-endian (nIn={swapped[0]}, "
                         f"nOut={swapped[1]} byte-swapped); only little-endian files are read")
    if n < 1 or n_out < 1:
        raise ValueError(f"corrupt LWPR C binary file: nIn={n}, nOut={n_out}")
    kernel = cur.int("kernel")
    if kernel not in _KERNEL_NAMES:
        raise ValueError(f"LWPR C binary file has unknown kernel code {kernel} "
                         f"(0 Gaussian, 1 BiSquare)")
    name_len = cur.int("name length")
    if name_len < 0:
        raise ValueError(f"corrupt LWPR C binary file: name length {name_len}")
    # everything up to the first SUBM is fixed by n, n_out and the name: check it fits
    cur.need(_header_bytes(n, n_out, name_len) - cur.pos, f"the header of a model with "
             f"nIn={n}, nOut={n_out}, a name of {name_len} bytes")
    name = cur.raw(name_len, "name").decode("latin-1") if name_len > 0 else None
    n_data = cur.int("n_data")
    if n_data < 0:
        raise ValueError(f"corrupt LWPR C binary file: n_data={n_data}")
    fields = {f: _read_value(cur, k, n, 0, n_out, f) for f, k in MODEL_FIELDS}
    subs = []
    min_rf = _rf_bytes(n, 1)
    used = 0
    for dim in range(n_out):
        cur.tag(BINARY_SUB, f"start of sub-model {dim}")
        got = cur.int(f"sub-model {dim} index")
        if got != dim:
            raise ValueError(f"corrupt LWPR C binary file: sub-model {dim} is labelled {got}")
        num = cur.int(f"sub-model {dim} numRFS")
        n_pruned = cur.int(f"sub-model {dim} n_pruned")
        if num < 0 or n_pruned < 0:
            raise ValueError(f"corrupt LWPR C binary file: sub-model {dim} has numRFS={num}, "
                             f"n_pruned={n_pruned}")
        cur.need(num * min_rf, f"sub-model {dim} with {num} RFs")
        used += num * (_RF_PY_COST + min_rf)
        if used > budget:
            raise ValueError(f"LWPR C binary file: sub-model {dim} with {num} RFs needs more "
                             f"than the {budget} bytes allowed (pass max_bytes= to allow "
                             "more)")
        sub = CSubModel(n_pruned)
        for k in range(num):
            where = f"RF {k} of sub-model {dim}"
            cur.tag(BINARY_RF, where)
            R = cur.int(f"{where}: nReg")
            if not 1 <= R <= n:
                raise ValueError(f"corrupt LWPR C binary file: {where} has nReg={R} "
                                 f"(must be 1..{n})")
            cur.need(_rf_bytes(n, R) - 8, where)
            rf: dict[str, Any] = {"nReg": R}
            for f, kind in RF_FIELDS:
                rf[f] = _read_value(cur, kind, n, R, n_out, f"{where}: {f}")
            sub.rfs.append(rf)
        subs.append(sub)
    cur.tag(BINARY_END, "end of file marker")
    if cur.left:
        raise ValueError(f"LWPR C binary file has {cur.left} unexpected bytes after the end "
                         f"marker (offset {cur.pos})")
    return CModel(n, n_out, kernel, name, n_data, fields, subs)


def _pack_value(parts: list[bytes], kind: str, v: Any) -> None:
    if kind == "i":
        parts.append(struct.pack("<i", int(v)))
    elif kind == "1":
        parts.append(struct.pack("<d", float(v)))
    elif kind == "nn":
        parts.append(np.ascontiguousarray(np.asarray(v, dtype="<f8").T).tobytes())
    else:  # vectors; "nR" rows are the file's columns already
        parts.append(np.ascontiguousarray(np.asarray(v, dtype="<f8")).tobytes())


def format_binary(cm: CModel) -> bytes:
    """The bytes ``lwpr_write_binary`` writes for this model."""
    parts = [BINARY_MAGIC, struct.pack("<4i", BINARY_VERSION, cm.n_in, cm.n_out, cm.kernel)]
    name = (cm.name or "").encode("latin-1", errors="replace")
    parts += [struct.pack("<i", len(name)), name, struct.pack("<i", cm.n_data)]
    for f, kind in MODEL_FIELDS:
        _pack_value(parts, kind, cm.fields[f])
    for dim, sub in enumerate(cm.subs):
        parts.append(BINARY_SUB + struct.pack("<3i", dim, len(sub.rfs), sub.n_pruned))
        for rf in sub.rfs:
            parts.append(BINARY_RF + struct.pack("<i", rf["nReg"]))
            for f, kind in RF_FIELDS:
                _pack_value(parts, kind, rf[f])
    parts.append(BINARY_END)
    return b"".join(parts)


# ============================================================================ XML
def _xml_fmt(first: float) -> str:
    a = abs(first)
    return "%12.6e" if a != 0.0 and (a >= 1000 or a < 0.01) else "%12.6f"


def _xml_matrix(out: list[str], level: int, name: str, A: np.ndarray) -> None:
    """``lwpr_xml_write_matrix``: rows of the matrix, the format chosen by element (0,0)."""
    t = "\t" * level
    out.append(f"{t}<matrix name='{name}' rows='{A.shape[0]}' columns='{A.shape[1]}'>\n")
    fmt = _xml_fmt(float(A[0, 0]))
    for row in A:
        out.append(t + "".join(" " + fmt % v for v in row) + "\n")
    out.append(f"{t}</matrix>\n")


def _xml_vector(out: list[str], level: int, name: str, v: np.ndarray) -> None:
    t = "\t" * level
    out.append(f"{t}<vector name='{name}' length='{len(v)}'>\n")
    fmt = _xml_fmt(float(v[0]))
    for x in v:
        out.append(f"{t} {fmt % x}\n")
    out.append(f"{t}</vector>\n")


def _xml_scalar(out: list[str], level: int, name: str, v: float) -> None:
    t = "\t" * level
    if v == 0.0:
        out.append(f"{t}<scalar name='{name}'> 0.0 </scalar>\n")
    else:
        out.append(f"{t}<scalar name='{name}'> {_xml_fmt(v) % v} </scalar>\n")


def _xml_int(out: list[str], level: int, name: str, v: int) -> None:
    t = "\t" * level
    out.append(f"{t}<integer name='{name}'> {int(v)} </integer>\n")


def _xml_value(out: list[str], level: int, name: str, kind: str, v: Any) -> None:
    if kind == "i":
        _xml_int(out, level, name, v)
    elif kind == "1":
        _xml_scalar(out, level, name, v)
    elif kind == "nn":
        _xml_matrix(out, level, name, np.asarray(v))
    elif kind == "nR":
        _xml_matrix(out, level, name, np.asarray(v).T)
    else:
        _xml_vector(out, level, name, np.asarray(v))


def _xml_attr(s: str) -> str:
    return (s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace("'", "&apos;").replace('"', "&quot;"))


def format_xml(cm: CModel) -> str:
    """The text ``lwpr_write_xml`` writes for this model (same layout and number formats)."""
    out = ["<?xml version='1.0' encoding='US-ASCII' ?>\n"]
    name = f"name='{_xml_attr(cm.name)}' " if cm.name is not None else ""
    out.append(f"<LWPR {name}nIn='{cm.n_in}' nOut='{cm.n_out}' "
               f"kernel='{_KERNEL_XML[cm.kernel]}'>\n")
    _xml_int(out, 1, "n_data", cm.n_data)
    for f, kind in MODEL_FIELDS:
        _xml_value(out, 1, f, kind, cm.fields[f])
    for dim, sub in enumerate(cm.subs):
        out.append(f"\t<SubModel out_dim='{dim}' numRFS='{len(sub.rfs)}'>\n")
        _xml_int(out, 2, "n_pruned", sub.n_pruned)
        for rf in sub.rfs:
            out.append(f"\t\t<ReceptiveField nReg='{rf['nReg']}'>\n")
            for f, kind in RF_FIELDS:
                _xml_value(out, 3, f, kind, rf[f])
            out.append("\t\t</ReceptiveField>\n")
        out.append("\t</SubModel>\n")
    out.append("</LWPR>\n")
    return "".join(out)


class _Node:
    __slots__ = ("attrs", "children", "line", "nchars", "tag", "text")

    def __init__(self, tag: str, attrs: dict[str, str], line: int) -> None:
        self.tag, self.attrs, self.line = tag, attrs, line
        self.children: list[_Node] = []
        self.text: list[str] | None = []
        self.nchars = 0


#: Which elements may appear inside which (the C library's XML); any other is refused as
#: it opens, before a tree of it is built.
_XML_FIELD_TAGS = frozenset(("integer", "scalar", "vector", "matrix"))
_XML_CHILDREN: dict[str, frozenset[str]] = {
    "": frozenset(("LWPR",)), "LWPR": _XML_FIELD_TAGS | {"SubModel"},
    "SubModel": frozenset(("integer", "ReceptiveField")), "ReceptiveField": _XML_FIELD_TAGS,
}
#: Estimated bytes of Python objects per element of the tree and per piece of text.
_XML_NODE_COST, _XML_TEXT_COST = 600, 64
_XML_CHUNK = 1 << 20


def _xml_tree(data: Any, budget: int | None = None) -> _Node:
    """Parse XML with expat into a small tree; DOCTYPE and entity declarations are refused,
    so no entity can be defined, let alone expanded (no billion laughs, no external files).

    Bounded: the text is fed to expat in chunks; an element the C library's format does
    not have where it appears is refused as it opens; the text of one field may not be
    longer than its largest possible value (from the root's nIn / nOut); the memory of
    the tree (estimated per element and per character) may not exceed ``budget`` (default
    from the text's size). So no tree is built beyond what a model of that size holds."""
    size = len(data)
    if budget is None:
        budget = max(MODEL_FLOOR, MODEL_RATIO * size)
    # a UTF-16 file (byte order mark) is read as UTF-16 whatever its declaration says
    # (a file converted from the library's US-ASCII keeps that declaration)
    p = expat.ParserCreate("UTF-16" if bytes(data[:2]) in _UTF16_BOMS else None)
    root = _Node("", {}, 0)
    stack = [root]
    cost = [0, 1 << 62]  # bytes used, longest field text (set from the root's attributes)

    def refuse(*_: Any) -> None:
        raise ValueError(f"LWPR XML file has a DOCTYPE or entity declaration (line "
                         f"{p.CurrentLineNumber}); the C library never writes one, and it "
                         f"is refused for safety")

    def charge(nbytes: int) -> None:
        cost[0] += nbytes
        if cost[0] > budget:
            raise ValueError(f"LWPR XML file needs more than {budget} bytes to parse (line "
                             f"{p.CurrentLineNumber}; pass max_bytes= to allow more)")

    def start(tag: str, attrs: dict[str, str]) -> None:
        parent = stack[-1].tag
        if not parent and tag != "LWPR":
            raise ValueError(f"XML file whose root element is <{tag}>, not an LWPR model")
        if tag not in _XML_CHILDREN.get(parent, ()):
            raise ValueError(f"LWPR XML file: unexpected <{tag}> in "
                             f"{'<' + parent + '>' if parent else 'the document'} (line "
                             f"{p.CurrentLineNumber})")
        if tag == "LWPR":  # the largest field it can have: n×n numbers (or n_out)
            try:
                n, n_out = int(attrs.get("nIn", "1")), int(attrs.get("nOut", "1"))
            except ValueError:
                n = n_out = 1  # reported by parse_xml
            if n >= 1 and n_out >= 1:
                check_model_budget(n, n_out, 0, size, budget)
                cost[1] = 48 * max(n * n, n_out) + 4096
        node = _Node(tag, attrs, p.CurrentLineNumber)
        charge(_XML_NODE_COST + sum(len(k) + len(v) for k, v in attrs.items()))
        stack[-1].children.append(node)
        stack.append(node)
        node.text = [] if tag in _XML_FIELD_TAGS else None  # type: ignore[assignment]

    def end(tag: str) -> None:
        stack.pop()

    def chars(s: str) -> None:
        node = stack[-1]
        if node.text is None:  # text between elements: only layout whitespace is read
            return
        node.text.append(s)
        node.nchars += len(s)
        if node.nchars > cost[1]:
            raise ValueError(f"LWPR XML file: the text of <{node.tag}> at line {node.line} "
                             f"is longer than any value of the model can be")
        charge(_XML_TEXT_COST + len(s))

    p.StartDoctypeDeclHandler = refuse
    p.EntityDeclHandler = refuse
    p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    p.StartElementHandler = start
    p.EndElementHandler = end
    p.CharacterDataHandler = chars
    p.buffer_text = True
    try:
        view = memoryview(data)
        for pos in range(0, size, _XML_CHUNK):
            p.Parse(bytes(view[pos:pos + _XML_CHUNK]), False)
        p.Parse(b"", True)
    except expat.ExpatError as exc:
        raise ValueError(f"malformed LWPR XML file: {exc}") from None
    if len(root.children) != 1:
        raise ValueError("malformed LWPR XML file: no root element")
    return root.children[0]


def _attr_int(node: _Node, key: str, what: str) -> int:
    v = node.attrs.get(key)
    if v is None:
        raise ValueError(f"LWPR XML file: <{node.tag}> at line {node.line} has no '{key}' "
                         f"({what})")
    try:
        return int(v.strip())
    except ValueError:
        raise ValueError(f"LWPR XML file: <{node.tag}> at line {node.line} has {key}={v!r}, "
                         f"not an integer") from None


def _xml_field(node: _Node, kind: str, n: int, R: int, n_out: int, where: str) -> Any:
    """The value of one <integer>/<scalar>/<vector>/<matrix> element, shape-checked."""
    name = node.attrs.get("name")
    tokens = "".join(node.text).split()
    what = f"{where}'{name}' (line {node.line})"
    want_tag = {"i": "integer", "1": "scalar", "nn": "matrix", "nR": "matrix"}.get(kind, "vector")
    if node.tag != want_tag:
        raise ValueError(f"LWPR XML file: {what} is a <{node.tag}>, expected <{want_tag}>")
    if kind == "i":
        if len(tokens) != 1:
            raise ValueError(f"LWPR XML file: {what} must hold one integer, has {len(tokens)} "
                             f"values")
        try:
            return int(tokens[0])
        except ValueError:
            raise ValueError(f"LWPR XML file: {what} holds {tokens[0]!r}, not an integer") \
                from None
    count = _count(kind, n, R, n_out)
    if kind in ("nn", "nR"):
        rows, cols = (n, n) if kind == "nn" else (n, R)
        got = (_attr_int(node, "rows", "rows"), _attr_int(node, "columns", "columns"))
        if got != (rows, cols):
            raise ValueError(f"LWPR XML file: {what} is declared {got[0]}x{got[1]}, must be "
                             f"{rows}x{cols}")
    elif kind != "1":
        got_n = _attr_int(node, "length", "length")
        if got_n != count:
            raise ValueError(f"LWPR XML file: {what} is declared with length {got_n}, must be "
                             f"{count}")
    if len(tokens) != count:
        raise ValueError(f"LWPR XML file: {what} holds {len(tokens)} numbers, must be {count}")
    try:
        a = np.array([float(t) for t in tokens])
    except ValueError as exc:
        raise ValueError(f"LWPR XML file: {what}: {exc}") from None
    if kind == "1":
        return float(a[0])
    if kind == "nn":
        return a.reshape(n, n)  # the text is the matrix row by row
    if kind == "nR":
        return a.reshape(n, R).T.copy()
    return a


def _xml_fields(node: _Node, spec: tuple[tuple[str, str], ...], n: int, R: int, n_out: int,
                where: str, skip: set[str], optional: dict[str, Any]) -> dict[str, Any]:
    kinds = dict(spec)
    got: dict[str, Any] = {}
    for ch in node.children:
        if ch.tag in skip:
            continue
        name = ch.attrs.get("name")
        if ch.tag not in ("integer", "scalar", "vector", "matrix") or name is None:
            raise ValueError(f"LWPR XML file: unexpected <{ch.tag}> in {where or 'LWPR: '}"
                             f"(line {ch.line})")
        if name not in kinds:
            warnings.warn(f"LWPR XML file: ignoring unknown field {where}'{name}' "
                          f"(line {ch.line})", stacklevel=4)
            continue
        if name in got:
            raise ValueError(f"LWPR XML file: {where}'{name}' appears twice (line {ch.line})")
        got[name] = _xml_field(ch, kinds[name], n, R, n_out, where)
    for name, _ in spec:
        if name not in got:
            if name not in optional:
                raise ValueError(f"LWPR XML file: {where or 'LWPR: '}'{name}' is missing")
            got[name] = optional[name]() if callable(optional[name]) else optional[name]
    return got


def parse_xml(data: Any, budget: int | None = None) -> CModel:
    """Parse the text (bytes or any buffer) of a file written by ``lwpr_write_xml``;
    budget: most bytes the parse may take (default from the text's size)."""
    root = _xml_tree(data, budget)
    if root.tag != "LWPR":
        raise ValueError(f"XML file whose root element is <{root.tag}>, not an LWPR model")
    n = _attr_int(root, "nIn", "input dimension")
    n_out = _attr_int(root, "nOut", "output dimension")
    if n < 1 or n_out < 1:
        raise ValueError(f"LWPR XML file: nIn={n}, nOut={n_out}")
    kname = root.attrs.get("kernel", "Gaussian")
    kernels = {"Gaussian": 0, "BiSquare": 1, "Bisquare": 1}
    if kname not in kernels:
        raise ValueError(f"LWPR XML file has unknown kernel {kname!r} (Gaussian, BiSquare)")
    # Every field may be left out (the library then uses its defaults), so the declared
    # sizes alone must be affordable before anything of that size is made.
    check_model_budget(n, n_out, 0, len(data), budget)
    # The C reader's defaults (lwpr_init_model) for model fields the file leaves out.
    defaults: dict[str, Any] = {
        "n_data": 0, "mean_x": lambda: np.zeros(n), "var_x": lambda: np.zeros(n),
        "diag_only": 1, "update_D": 1, "meta": 0, "meta_rate": 250.0, "penalty": 1e-6,
        "init_alpha": lambda: np.full((n, n), 50.0), "norm_in": lambda: np.ones(n),
        "norm_out": lambda: np.ones(n_out), "init_D": lambda: 25.0 * np.eye(n),
        "init_M": lambda: 5.0 * np.eye(n), "w_gen": 0.1, "w_prune": 1.0,
        "init_lambda": 0.999, "final_lambda": 0.99999, "tau_lambda": 0.9999, "init_S2": 1e-10,
        "add_threshold": 0.5,
    }
    spec = (("n_data", "i"), *MODEL_FIELDS)
    # the sizes of every field are now checked against the numbers actually present, so n
    # and n_out are bounded by the text; the model's memory is checked by the caller
    top = _xml_fields(root, spec, n, 0, n_out, "", {"SubModel"}, defaults)
    subs: list[CSubModel | None] = [None] * n_out
    for node in root.children:
        if node.tag != "SubModel":
            continue
        dim = _attr_int(node, "out_dim", "output index")
        if not 0 <= dim < n_out or subs[dim] is not None:
            raise ValueError(f"LWPR XML file: SubModel out_dim={dim} at line {node.line} is out "
                             f"of range or repeated")
        nprune = [c for c in node.children if c.tag == "integer"
                  and c.attrs.get("name") == "n_pruned"]
        n_pruned = _xml_field(nprune[0], "i", n, 0, n_out, f"SubModel {dim}: ") if nprune else 0
        if not 0 <= n_pruned <= _INT32[1]:
            raise ValueError(f"LWPR XML file: SubModel {dim} has n_pruned={n_pruned} (must be "
                             f"0..{_INT32[1]})")
        sub = CSubModel(n_pruned)
        for ch in node.children:
            if ch.tag == "integer" and ch.attrs.get("name") == "n_pruned":
                continue
            if ch.tag != "ReceptiveField":
                raise ValueError(f"LWPR XML file: unexpected <{ch.tag}> in SubModel {dim} "
                                 f"(line {ch.line})")
            k = len(sub.rfs)
            R = _attr_int(ch, "nReg", "number of projections")
            where = f"RF {k} of sub-model {dim}: "
            if not 1 <= R <= n:
                raise ValueError(f"LWPR XML file: {where}nReg={R} (must be 1..{n})")
            rf = _xml_fields(ch, RF_FIELDS, n, R, n_out, where, set(),
                             {"w": 0.0, "s": lambda R=R: np.zeros(R)})
            rf["nReg"] = R
            sub.rfs.append(rf)
        declared = node.attrs.get("numRFS")
        if declared is not None and _attr_int(node, "numRFS", "RF count") != len(sub.rfs):
            raise ValueError(f"LWPR XML file: SubModel {dim} declares numRFS={declared} but "
                             f"holds {len(sub.rfs)} ReceptiveField elements")
        subs[dim] = sub
    missing = [d for d, s in enumerate(subs) if s is None]
    if missing:
        raise ValueError(f"LWPR XML file: no SubModel for output(s) {missing}")
    n_data = top.pop("n_data")
    if n_data < 0:
        raise ValueError(f"LWPR XML file: n_data={n_data}")
    return CModel(n, n_out, kernels[kname], root.attrs.get("name"), n_data, top,
                  [s for s in subs if s is not None])


# ============================================================================ validation
def _check(cm: CModel, tol: float) -> None:
    """Consistency of a parsed model: finiteness, flags, metric factors, divisors.

    tol: relative tolerance of D = MᵀM (1e-6 for binary files, as rlwpr's own .npz
    reader; looser for XML text). init_M is checked at the XML tolerance (1e-4) in
    every format: a model read from XML keeps its factor's bits, and a binary (or
    .npz) file written from it must load again.
    """
    f = cm.fields
    for name in ("diag_only", "update_D", "meta"):
        if f[name] not in (0, 1):
            raise ValueError(f"inconsistent LWPR C model: {name}={f[name]} (must be 0 or 1)")
    for name, kind in MODEL_FIELDS:
        if kind != "i" and not np.all(np.isfinite(f[name])):
            raise ValueError(f"inconsistent LWPR C model: {name} has NaN or inf")
    M0 = f["init_M"]
    m_tol = max(tol, 1e-4) * np.abs(f["init_D"]).max()
    if np.any(np.tril(M0, -1) != 0.0) or not np.allclose(M0.T @ M0, f["init_D"], rtol=0,
                                                         atol=m_tol):
        raise ValueError("inconsistent LWPR C model: init_M is not the upper triangular "
                         "Cholesky factor of init_D")
    diag = f["diag_only"] == 1
    off = ~np.eye(cm.n_in, dtype=bool)
    for dim, sub in enumerate(cm.subs):
        if not sub.rfs:
            continue
        rfs = sub.rfs

        def fail(bad: np.ndarray, what: str, dim: int = dim) -> None:
            """Raise for the first RF flagged in ``bad`` (one flag per RF)."""
            if np.any(bad):
                k = int(np.argmax(bad))
                raise ValueError(f"inconsistent LWPR C model: RF {k} of sub-model {dim} {what}")

        # vectorised over the sub-model's RFs: R-sized fields are ragged, so they are
        # checked concatenated, with the owning RF found from the offsets
        R = np.array([rf["nReg"] for rf in rfs])
        owner = np.repeat(np.arange(len(rfs)), R)
        for name, kind in RF_FIELDS:
            if kind == "i":
                vals = np.array([rf[name] for rf in rfs])
                bad = (vals != 0) & (vals != 1)
                fail(bad, f"has {name}={vals[np.argmax(bad)]} (must be 0 or 1)")
                continue
            v = np.concatenate([np.ravel(rf[name]) for rf in rfs])
            if kind == "1":
                per_rf = ~np.isfinite(v)
            elif kind == "R":
                per_rf = np.bincount(owner[~np.isfinite(v)], minlength=len(rfs)) > 0
            elif kind == "nR":  # one row of n per projection
                rows = ~np.isfinite(v.reshape(-1, cm.n_in)).all(axis=1)
                per_rf = np.bincount(owner[rows], minlength=len(rfs)) > 0
            else:  # "n", "nn": the same size for every RF
                per_rf = ~np.isfinite(v.reshape(len(rfs), -1)).all(axis=1)
            fail(per_rf, f"has NaN or inf in {name}")
        M = np.stack([rf["M"] for rf in rfs])
        D = np.stack([rf["D"] for rf in rfs])
        fail(np.any(np.tril(M, -1) != 0.0, axis=(1, 2)), "has an M that is not upper triangular")
        if diag:
            fail(np.any(M[:, off] != 0.0, axis=1) | np.any(D[:, off] != 0.0, axis=1),
                 "has off-diagonal D or M in a diag_only model")
        MtM = np.einsum("kji,kjl->kil", M, M)
        scale = np.maximum(np.abs(D).max(axis=(1, 2)), 1e-300)
        fail(np.abs(MtM - D).max(axis=(1, 2)) > tol * scale, "has D != MᵀM")
        for name, test, what in (("SSs2", lambda v: v <= 0, "SSs2 <= 0"),
                                 ("sum_w", lambda v: v <= 0, "sum_w <= 0"),
                                 ("n_data", lambda v: v < 0, "n_data < 0"),
                                 ("lambda", lambda v: (v <= 0) | (v > 1),
                                  "lambda outside (0, 1]")):
            v = np.concatenate([rf[name] for rf in rfs])
            fail(np.bincount(owner[test(v)], minlength=len(rfs)) > 0, f"has {what}")


# ============================================================================ mapping
def _simple(A: np.ndarray, diagonal: bool) -> Any:
    """A parameter matrix as the simplest value that rebuilds it exactly."""
    if diagonal:
        d = np.diag(A)
        if np.array_equal(A, np.diag(d)):
            return float(d[0]) if np.all(d == d[0]) else d.tolist()
        return A.tolist()
    return float(A[0, 0]) if np.all(A == A[0, 0]) else A.tolist()


def to_lwpr(cm: CModel) -> Any:
    """An :class:`rlwpr.LWPR` with the state of a parsed C model."""
    LWPR = NETWORK_CLASSES["LWPR"]
    f = cm.fields
    n, n_out = cm.n_in, cm.n_out
    params = {
        "init_D": _simple(f["init_D"], True), "init_alpha": _simple(f["init_alpha"], False),
        "penalty": f["penalty"], "w_gen": f["w_gen"], "w_prune": f["w_prune"],
        "add_threshold": f["add_threshold"], "diag_only": f["diag_only"] == 1,
        "update_D": f["update_D"] == 1, "meta": f["meta"] == 1, "meta_rate": f["meta_rate"],
        "init_lambda": f["init_lambda"], "final_lambda": f["final_lambda"],
        "tau_lambda": f["tau_lambda"], "init_S2": f["init_S2"],
        "kernel": _KERNEL_NAMES[cm.kernel], "w_cutoff": C_UPDATE_CUTOFF,
        "prune_rule": C_PRUNE_RULE, "norm_in": f["norm_in"].tolist(),
        "norm_out": f["norm_out"].tolist(),
    }
    try:
        model = LWPR(n, n_out, **params)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"LWPR C model has parameters rlwpr does not accept: {exc}") from None
    model._prm[L.prm_slice("init_m", n, n_out)] = f["init_M"].ravel()  # the file's bits, not ours
    lay = model._lay
    counts = [len(s.rfs) for s in cm.subs]
    model._ensure_capacity(max(counts))
    F, G, S = model._F, model._G, model._S
    init_s2, init_lam = f["init_S2"], f["init_lambda"]
    for j, sub in enumerate(cm.subs):
        for k, rf in enumerate(sub.rfs):
            row, g, R = F[j, k], G[j, k], rf["nReg"]
            row[:] = 0.0
            g[:] = 0.0
            row[L.F_BETA0], row[L.F_SUM_E2], row[L.F_SSP] = rf["beta0"], rf["sum_e2"], rf["SSp"]
            row[L.F_TRUST], row[L.F_NREG], row[L.F_W] = rf["trustworthy"], R, rf["w"]
            row[L.F_LAST] = -10.0  # as a newly created RF (only read by recurrent models)
            for slot, name in ((L.L_MEAN_X, "mean_x"), (L.L_VAR_X, "var_x")):
                row[lay[slot]:lay[slot] + n] = rf[name]
            # projection slots beyond R hold what a new RF holds there (lwpr.md §2)
            for slot, fill in ((L.L_SSS2, init_s2), (L.L_SUM_W, 1e-10), (L.L_N_DATA, 1e-10),
                               (L.L_LAMBDA, init_lam)):
                row[lay[slot]:lay[slot] + n] = fill
            for slot, name in ((L.L_BETA, "beta"), (L.L_SSS2, "SSs2"), (L.L_SSYRES, "SSYres"),
                               (L.L_H, "H"), (L.L_R, "r"), (L.L_SUM_W, "sum_w"),
                               (L.L_N_DATA, "n_data"), (L.L_LAMBDA, "lambda"),
                               (L.L_SUM_ECV2, "sum_e_cv2")):
                row[lay[slot]:lay[slot] + R] = rf[name]
            for slot, name in ((L.L_MM, "M"), (L.L_DD, "D"), (L.L_ALPHA, "alpha"),
                               (L.L_B, "b"), (L.L_HM, "h")):
                row[lay[slot]:lay[slot] + n * n] = rf[name].ravel()
            for slot, name in ((L.L_U, "U"), (L.L_P, "P"), (L.L_SXY, "SXresYres"),
                               (L.L_SSX, "SSXres")):
                row[lay[slot]:lay[slot] + R * n] = rf[name].ravel()
            g[:n] = rf["c"]
            g[n:2 * n] = np.diag(rf["D"])
        S[j, L.S_NUM_RFS] = len(sub.rfs)
        S[j, L.S_N_PRUNED] = sub.n_pruned
        S[j, L.S_N_UPDATES] = cm.n_data
        S[j, L.S_PREV_WIN] = -1.0
    model._norm_auto = (False, False)
    model._c_file_info = {
        "key": _info_key(model), "name": cm.name, "mean_x": f["mean_x"].copy(),
        "var_x": f["var_x"].copy(), "s": [[rf["s"].copy() for rf in s.rfs] for s in cm.subs],
    }
    return model


def _info_key(model: Any) -> tuple:
    return (model.n_data, tuple(model.num_rfs), tuple(model.n_pruned))


def c_format_problems(model: Any) -> list[str]:
    """Why ``model`` cannot be written in a C library format (empty: it can)."""
    if type(model) is not NETWORK_CLASSES["LWPR"]:
        return [f"{type(model).__name__} models (the C library implements LWPR only)"]
    p = model._params
    bad = []
    if p["w_cutoff"] != C_UPDATE_CUTOFF:
        bad.append(f"w_cutoff={p['w_cutoff']!r} (the C library's update cut-off is fixed at "
                   f"{C_UPDATE_CUTOFF})")
    if p["prune_rule"] != C_PRUNE_RULE:
        bad.append(f"prune_rule={p['prune_rule']!r} (the C library prunes as "
                   f"prune_rule={C_PRUNE_RULE!r})")
    if p["max_rfs"] is not None:
        bad.append(f"max_rfs={p['max_rfs']!r} (the C library has no cap on RFs)")
    if not p["add_projections"]:
        bad.append("add_projections=False (the C library always may add projections)")
    if p["lookup"] != "full":
        bad.append(f"lookup={p['lookup']!r} (the C library always scans every RF)")
    if p["kernel"] not in _KERNEL_NAMES.values():
        bad.append(f"kernel={p['kernel']!r} (the C library has {sorted(_KERNEL_NAMES.values())})")
    if not _INT32[0] <= model.n_data <= _INT32[1] or max(model.n_pruned) > _INT32[1]:
        bad.append("counts beyond the C library's 32-bit integers")
    return bad


def from_lwpr(model: Any) -> CModel:
    """The C library's view of an :class:`rlwpr.LWPR` (refuses what the format cannot hold)."""
    bad = c_format_problems(model)
    if bad:
        raise ValueError("cannot save in an LWPR C library format: " + "; ".join(bad))
    n, n_out = model.n_in, model.n_out
    prm, lay = model._prm, model._lay
    info = getattr(model, "_c_file_info", None)
    fresh = info is not None and info["key"] == _info_key(model)
    p = model._params
    fields: dict[str, Any] = {
        "mean_x": info["mean_x"] if fresh else np.zeros(n),
        "var_x": info["var_x"] if fresh else np.zeros(n),
        "diag_only": int(bool(p["diag_only"])), "update_D": int(bool(p["update_D"])),
        "meta": int(bool(p["meta"])), "meta_rate": prm[L.P_META_RATE],
        "penalty": prm[L.P_PENALTY],
        "init_alpha": prm[L.prm_slice("init_alpha", n, n_out)].reshape(n, n),
        "norm_in": model.norm_in, "norm_out": model.norm_out,
        "init_D": prm[L.prm_slice("init_d", n, n_out)].reshape(n, n),
        "init_M": prm[L.prm_slice("init_m", n, n_out)].reshape(n, n),
        "w_gen": prm[L.P_W_GEN], "w_prune": prm[L.P_W_PRUNE],
        "init_lambda": prm[L.P_INIT_LAMBDA], "final_lambda": prm[L.P_FINAL_LAMBDA],
        "tau_lambda": prm[L.P_TAU_LAMBDA], "init_S2": prm[L.P_INIT_S2],
        "add_threshold": prm[L.P_ADD_THRESHOLD],
    }
    subs = []
    for j in range(n_out):
        sub = CSubModel(model.n_pruned[j])
        for k in range(model.num_rfs[j]):
            row, g = model._F[j, k], model._G[j, k]
            R = int(row[L.F_NREG])
            rf: dict[str, Any] = {"nReg": R}

            def vec(slot: int, size: int, row: np.ndarray = row) -> np.ndarray:
                return row[lay[slot]:lay[slot] + size]

            for name, slot in (("D", L.L_DD), ("M", L.L_MM), ("alpha", L.L_ALPHA),
                               ("h", L.L_HM), ("b", L.L_B)):
                rf[name] = vec(slot, n * n).reshape(n, n)
            for name, slot in (("U", L.L_U), ("P", L.L_P), ("SXresYres", L.L_SXY),
                               ("SSXres", L.L_SSX)):
                rf[name] = vec(slot, R * n).reshape(R, n)
            for name, slot in (("beta", L.L_BETA), ("SSs2", L.L_SSS2), ("SSYres", L.L_SSYRES),
                               ("H", L.L_H), ("r", L.L_R), ("sum_w", L.L_SUM_W),
                               ("sum_e_cv2", L.L_SUM_ECV2), ("n_data", L.L_N_DATA),
                               ("lambda", L.L_LAMBDA)):
                rf[name] = vec(slot, R)
            rf["mean_x"], rf["var_x"] = vec(L.L_MEAN_X, n), vec(L.L_VAR_X, n)
            rf["c"] = g[:n]
            rf["beta0"], rf["sum_e2"], rf["SSp"] = row[L.F_BETA0], row[L.F_SUM_E2], row[L.F_SSP]
            rf["trustworthy"] = int(row[L.F_TRUST] != 0.0)
            rf["w"] = row[L.F_W]
            rf["s"] = info["s"][j][k] if fresh else np.zeros(R)
            sub.rfs.append(rf)
        subs.append(sub)
    name = info["name"] if fresh else None
    return CModel(n, n_out, int(prm[L.P_KERNEL]), name, model.n_data, fields, subs)


# ============================================================================ files
_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")


def sniff(head: bytes) -> str | None:
    """What a file's first bytes say it is: "lwpr-binary", "gzip", "lwpr-xml" (an XML
    document, UTF-8 or UTF-16 (with a byte order mark); its root element is checked on
    parsing), "npz" or None."""
    if head.startswith(BINARY_MAGIC):
        return "lwpr-binary"
    if head.startswith(GZIP_MAGIC):
        return "gzip"
    if head.startswith(b"PK\x03\x04") or head.startswith(b"PK\x05\x06"):
        return "npz"
    if head[:2] in _UTF16_BOMS:  # expat reads UTF-16 itself
        codec = "utf-16-le" if head[:2] == b"\xff\xfe" else "utf-16-be"
        text = head[2:len(head) - len(head) % 2].decode(codec, errors="replace")
        return "lwpr-xml" if text.lstrip().startswith(("<?xml", "<LWPR")) else None
    h = head.lstrip(b"\xef\xbb\xbf").lstrip()
    if h.startswith(b"<?xml") or h.startswith(b"<LWPR"):
        return "lwpr-xml"
    return None


def _gunzip(raw: Any, limit: int) -> bytes:
    """The decompressed contents of gzip data ``raw`` (any buffer), inflated in chunks:
    refused as soon as more than ``limit`` bytes come out (nothing of that size is
    reserved up front). Several members are read one after the other, as gzip does."""
    view = memoryview(raw)
    out = bytearray()
    d = zlib.decompressobj(16 + zlib.MAX_WBITS)
    pos, chunk, pending = 0, 1 << 20, b""
    try:
        while True:
            if not pending:
                if pos >= len(view):
                    break
                pending = bytes(view[pos:pos + chunk])
                pos += len(pending)
            if d.eof:  # one member ended: another follows, or zero padding (as gzip reads)
                if not pending.strip(b"\0"):
                    pending = b""
                    continue
                d = zlib.decompressobj(16 + zlib.MAX_WBITS)
            out += d.decompress(pending, limit + 1 - len(out))
            if len(out) > limit:
                raise ValueError(f"gzip file decompresses to more than {limit} bytes (the "
                                 f"limit for a compressed file of {len(view)} bytes; pass "
                                 "max_bytes= to allow more); refused")
            pending = d.unused_data if d.eof else d.unconsumed_tail
        if not d.eof:
            raise ValueError("corrupt gzip data: truncated (the compressed stream ends early)")
    except zlib.error as exc:
        raise ValueError(f"corrupt gzip data: {exc}") from None
    return bytes(out)


def gzip_limit(compressed_bytes: int, budget: int | None = None) -> int:
    """Most bytes a gzip file of ``compressed_bytes`` may inflate to: ``budget`` when the
    caller gives one, else max(GZIP_FLOOR, GZIP_RATIO × its size)."""
    if budget is not None:
        return budget
    return max(GZIP_FLOOR, GZIP_RATIO * compressed_bytes)


def parse_bytes(data: Any, budget: int | None = None) -> tuple[CModel, str]:
    """Parse a C model file's contents (binary, XML, or either gzip-compressed; bytes or
    any buffer, e.g. an mmap of the file).

    budget: most bytes decompressing and parsing may take (default from the size).
    Returns the model and which format it was in ("lwpr-binary" | "lwpr-xml").
    """
    kind = sniff(bytes(data[:64]))
    if kind == "gzip":
        data = _gunzip(data, gzip_limit(len(data), budget))
        kind = sniff(data[:64])
        if kind not in ("lwpr-binary", "lwpr-xml"):
            raise ValueError("gzip file that holds no LWPR C model (binary or XML)")
    if kind == "lwpr-binary":
        cm, tol = parse_binary(data, budget), 1e-6
    elif kind == "lwpr-xml":
        cm, tol = parse_xml(data, budget), 1e-4
        _unround_divisors(cm)
    else:
        raise ValueError(f"not an LWPR C model file (starts with {bytes(data[:8])!r})")
    check_model_budget(cm.n_in, cm.n_out, max([len(s.rfs) for s in cm.subs] + [0]), len(data),
                       budget)
    _check(cm, tol)
    return cm, kind


def _unround_divisors(cm: CModel) -> None:
    """XML text keeps 6 decimals where a vector's first element is in [0.01, 1000) (the C
    library's "%12.6f"): an RF's SSs2 / sum_w below 5e-7 is then written as 0, which
    would be a division by zero. Read such an exact 0 as what a new projection holds
    (init_S2, 1e-10), so that a model's own XML file loads again."""
    init_s2 = float(cm.fields["init_S2"])
    for sub in cm.subs:
        for rf in sub.rfs:
            for name, fill in (("SSs2", init_s2), ("sum_w", 1e-10)):
                v = rf[name]
                if np.any(v == 0.0):
                    rf[name] = np.where(v == 0.0, fill, v)


def load(path: str | os.PathLike[str], max_bytes: int | None = None) -> Any:
    """Read an LWPR C library model file (binary, XML, or gzip of either) as an ``LWPR``.

    Only a regular file is read (a FIFO, device or unreadable pseudo-file is refused), and
    never whole up front: it is mapped into memory and parsed where its declared sizes
    say; gzip data are inflated in chunks up to the limit. ``max_bytes``: most bytes the
    call may allocate (decompressed data, the parsed record, the model); default
    max(256 MB, 16 × the file size) (a gzip file: its inflated size at most
    max(64 MB, 16 × its size))."""
    where = os.fspath(path)
    limit = None if max_bytes is None else check_max_bytes(max_bytes)

    def error(msg: str) -> ValueError:
        return ValueError(f"{where!r}: not a readable LWPR C model file: {msg}")

    fh, size = open_regular(path, error)
    with fh:
        try:
            fh.read(1)
            buf: Any = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) if size else b""
        except (OSError, ValueError) as exc:
            raise error(f"cannot read: {getattr(exc, 'strerror', None) or exc} (not a "
                        "readable regular file)") from None
        try:
            cm, _ = parse_bytes(buf, limit if limit is not None else default_budget(size))
            return to_lwpr(cm)
        except ValueError as exc:
            raise ValueError(f"{where!r}: {exc}") from None
        finally:
            if isinstance(buf, mmap.mmap):
                with contextlib.suppress(BufferError):
                    buf.close()


def save(model: Any, path: str | os.PathLike[str], fmt: str) -> None:
    """Write ``model`` as the C library would (fmt "lwpr-binary" or "lwpr-xml").

    The record is taken under the model's lock and holds copies of its arrays, so an
    update in another thread cannot change what is written (the text is formatted
    after the lock is released, from the snapshot)."""
    with model._lock:  # one consistent state, not one half-way through an update
        cm = copy.deepcopy(from_lwpr(model))
    data = format_binary(cm) if fmt == "lwpr-binary" else \
        format_xml(cm).encode("ascii", errors="xmlcharrefreplace")
    atomic_write(path, lambda fh: fh.write(data))  # as the project's own files


__all__ = ["CModel", "CSubModel", "c_format_problems", "format_binary", "format_xml",
           "from_lwpr", "load", "parse_binary", "parse_bytes", "parse_xml", "save", "sniff",
           "to_lwpr"]
