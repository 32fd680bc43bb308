"""Griffe extension for the API reference (``mkdocs.yml``): the docstrings' reST markup in Markdown.

tiltbench's docstrings are Google style with reST inline markup (the form Sphinx and IDEs
read): ``` ``code`` ```, ``:class:`~tiltbench.x.Y` `` and ``.. code-block:: c``. This turns
them into what mkdocstrings renders: single-backtick code, cross-references
``[`Y`][tiltbench.x.Y]`` (checked by ``mkdocs build --strict``) and fenced code blocks. A role
whose target is not a public object of the reference (a private helper, a name from another
package) stays plain code, so every link the site has resolves.
"""

from __future__ import annotations

import re
import textwrap
from typing import Any

import griffe

ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|obj|exc):`(~?)([\w.]+)(\(\))?`")
LITERAL = re.compile(r"(?<!`)``(?!`)(.+?)(?<!`)``(?!`)", re.S)  # not a ``` fence
CODE_BLOCK = re.compile(r"^([ \t]*)\.\. code-block:: *(\w*)\n\n((?:\1[ \t]+.*\n|[ \t]*\n)+)",
                        re.M)


def _public(path: str) -> bool:
    return not any(part.startswith("_") for part in path.split("."))


class RestToMarkdown(griffe.Extension):
    """Rewrite every docstring of the package once it is loaded (module docstring)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Walk the loaded package and convert each docstring in place."""
        self.root = pkg
        self._walk(pkg, set())

    def _walk(self, obj: griffe.Object, seen: set[str]) -> None:
        if obj.path in seen:
            return
        seen.add(obj.path)
        if obj.docstring is not None:
            obj.docstring.value = self.convert(obj.docstring.value, obj)
        for member in obj.members.values():
            if not member.is_alias:
                self._walk(member, seen)

    def _lookup(self, path: str) -> str | None:
        """The path of ``path``'s object if the reference renders it, else None.

        Rendered: public, its own member (not inherited) at every step, and, below module
        level, with a docstring at every step (the reference hides the undocumented).
        """
        if not path.startswith(self.root.path + "."):
            return None
        obj: griffe.Object = self.root
        try:
            for part in path[len(self.root.path) + 1:].split("."):
                obj = obj.members[part]
                if obj.is_alias:
                    obj = obj.final_target
        except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
        chain, node = [], obj
        while node is not None and not node.is_module:
            chain.append(node)
            node = node.parent
        if not _public(obj.path) or any(n.docstring is None for n in chain):
            return None
        return obj.path

    def _resolve(self, name: str, where: griffe.Object) -> str | None:
        candidates = [name]
        scope: griffe.Object | None = where
        while scope is not None:
            candidates.append(f"{scope.path}.{name}")
            scope = scope.parent
        for cand in candidates:
            path = self._lookup(cand)
            if path is not None:
                return path
        return None

    def convert(self, text: str, where: griffe.Object) -> str:
        """One docstring: code blocks fenced, roles linked or coded, literals coded."""

        def block(m: re.Match) -> str:
            body = textwrap.dedent(m.group(3)).strip("\n")
            fence = f"{m.group(1)}```{m.group(2)}"
            return f"{fence}\n{textwrap.indent(body, m.group(1))}\n{m.group(1)}```\n\n"

        text = CODE_BLOCK.sub(block, text)

        def role(m: re.Match) -> str:
            short, name, call = m.group(1) == "~", m.group(2), m.group(3) or ""
            shown = (name.rsplit(".", 1)[-1] if short else name) + call
            target = self._resolve(name, where)
            return f"[`{shown}`][{target}]" if target else f"`{shown}`"

        text = ROLE.sub(role, text)
        return LITERAL.sub(lambda m: f"`{m.group(1)}`", text)
