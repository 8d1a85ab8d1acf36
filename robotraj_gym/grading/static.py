"""Static "forbidden use" checks on submitted code.

A question can list modules its answer may not use (``"forbid":
["robotraj_gym.planning"]``), typically the reference implementation that
students have installed. Every code cell the grader runs is parsed (IPython
syntax such as ``%magic`` and ``!cmd`` is translated first) and the
question gets 0 when the code

* imports the module or anything in it (``import``, ``from ... import``),
  or imports everything (``*``) from a parent package;
* reaches it through attributes of an imported parent package
  (``import robotraj_gym as rg; rg.planning.lspb``), or reaches one of its
  public names through another module of the same package
  (``robotraj_gym.plotting.chapter_lspb.lspb``), or asks a package for an
  attribute by name (``getattr(rg, ...)``);
* uses dynamic imports or code built from strings, which could hide the
  above: ``__import__`` (however it is reached), ``importlib``,
  ``sys.modules``, ``exec``, ``eval``, ``compile``, looking names up in
  ``builtins``/``__builtins__`` by string, or a string naming the module.

This is a deterrent with readable reasons, not a proof: the reasons go into
the feedback and the report, so the instructor can look at borderline cases.
"""

from __future__ import annotations

import ast
import functools
import importlib
from dataclasses import dataclass

_DYNAMIC_NAMES = ("__import__", "exec", "eval", "compile", "importlib", "__loader__", "__spec__")
# Namespaces through which __import__ can be fetched by name.
_BUILTIN_NAMESPACES = ("builtins", "__builtins__")


@dataclass(frozen=True)
class Finding:
    cell: int
    line: int
    what: str

    def __str__(self) -> str:
        return f"cell {self.cell}, line {self.line}: {self.what}"


def _python_source(source: str) -> str:
    try:
        from IPython.core.inputtransformer2 import TransformerManager  # lazy: IPython is optional and slow to import

        return TransformerManager().transform_cell(source)
    except Exception:
        return source


def _within(name: str, module: str) -> bool:
    return name == module or name.startswith(module + ".")


@functools.cache
def _public_names(module: str) -> frozenset[str]:
    """Public names a forbidden module exports (empty when it can't be imported here)."""
    try:
        mod = importlib.import_module(module)
    except Exception:
        return frozenset()
    names = getattr(mod, "__all__", None) or [n for n in dir(mod) if not n.startswith("_")]
    return frozenset(str(n) for n in names)


def _dotted(node: ast.AST, aliases: dict[str, str]) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name) and node.id in aliases:
        return ".".join([aliases[node.id], *reversed(parts)])
    return None


class _Scanner(ast.NodeVisitor):
    def __init__(self, forbidden: str, cell: int, lines: list[str], aliases: dict[str, str]):
        self.forbidden = forbidden
        self.package = forbidden.split(".")[0]
        self.exports = _public_names(forbidden)
        self.cell = cell
        self.lines = lines
        self.aliases = aliases  # shared across cells: names keep their binding
        self.findings: list[Finding] = []

    def _add(self, node: ast.AST, what: str) -> None:
        line = getattr(node, "lineno", 0)
        text = self.lines[line - 1].strip() if 0 < line <= len(self.lines) else ""
        self.findings.append(Finding(self.cell, line, f"{what}: `{text[:120]}`" if text else what))

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            if _within(alias.name, self.forbidden):
                self._add(node, f"imports {alias.name}")
            if alias.name.split(".")[0] == "importlib":
                self._add(node, f"imports {alias.name}")
            if alias.asname:
                self.aliases[alias.asname] = alias.name
            else:
                top = alias.name.split(".")[0]
                self.aliases[top] = top

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level or not node.module:
            return
        module = node.module
        for alias in node.names:
            full = f"{module}.{alias.name}"
            if alias.name == "*":
                if _within(module, self.forbidden) or _within(self.forbidden, module):
                    self._add(node, f"imports everything from {module}")
                continue
            if _within(module, self.forbidden) or _within(full, self.forbidden):
                self._add(node, f"imports {full}")
            elif module.split(".")[0] == self.package and alias.name in self.exports:
                self._add(node, f"imports {alias.name} (a name of {self.forbidden}) from {module}")
            elif module.split(".")[0] == "importlib" or full == "builtins.__import__":
                self._add(node, f"imports {full}")
            self.aliases[alias.asname or alias.name] = full

    def visit_Attribute(self, node: ast.Attribute) -> None:
        chain = _dotted(node, self.aliases)
        if chain is not None:
            if _within(chain, self.forbidden):
                self._add(node, f"uses {chain}")
                return  # one finding per chain
            if chain.split(".")[0] == self.package and node.attr in self.exports:
                self._add(node, f"uses {chain} (a name of {self.forbidden})")
                return
            if chain == "sys.modules":
                self._add(node, "uses sys.modules")
                return
        if node.attr == "__import__":
            self._add(node, "uses __import__")
            return
        self.generic_visit(node)

    def visit_Subscript(self, node: ast.Subscript) -> None:
        if isinstance(node.value, ast.Name) and node.value.id in _BUILTIN_NAMESPACES:
            self._add(node, f"looks up {node.value.id}[...] by name")
        self.generic_visit(node)

    def visit_Name(self, node: ast.Name) -> None:
        if node.id in _DYNAMIC_NAMES and isinstance(node.ctx, ast.Load):
            self._add(node, f"uses {node.id}")

    def visit_Call(self, node: ast.Call) -> None:
        if isinstance(node.func, ast.Name) and node.func.id in ("getattr", "vars") and node.args:
            target = _dotted(node.args[0], self.aliases)
            first = node.args[0]
            if target is not None and target.split(".")[0] == self.package:
                self._add(node, f"uses {node.func.id} on {target}")
            elif isinstance(first, ast.Name) and first.id in _BUILTIN_NAMESPACES:
                self._add(node, f"uses {node.func.id} on {first.id}")
        self.generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, str) and (
            self.forbidden in node.value or self.forbidden.replace(".", "/") in node.value
        ):
            self._add(node, f"names {self.forbidden} in a string")


def forbidden_uses(cells: list[tuple[int, str]], forbidden: str) -> list[Finding]:
    """Findings for one forbidden module in the given ``(cell index, source)`` pairs."""
    aliases: dict[str, str] = {}
    findings: list[Finding] = []
    for index, source in cells:
        code = _python_source(source)
        try:
            tree = ast.parse(code)
        except SyntaxError:
            continue  # it fails when it runs, too
        scanner = _Scanner(forbidden, index, code.splitlines(), aliases)
        scanner.visit(tree)
        findings.extend(scanner.findings)
    return findings


def forbid_reasons(cells: list[tuple[int, str]], forbid: tuple[str, ...], limit: int = 3) -> str | None:
    """Why a question with this ``forbid`` list gets 0, or None when the code is clean."""
    parts = []
    for module in forbid:
        findings = forbidden_uses(cells, module)
        if findings:
            shown = "; ".join(str(f) for f in findings[:limit])
            more = f" (and {len(findings) - limit} more)" if len(findings) > limit else ""
            parts.append(f"this question may not use {module}, and the notebook does: {shown}{more}")
    return " | ".join(parts) if parts else None
