"""How many comment and docstring lines of a source file carry run figures (seeds, episode
counts, "x / y" tallies, "0.80 against ..."):

    python docs/comment_figures.py systems/hit_skill.py diagrams/harness/evaluation.py
"""

import ast
import io
import re
import sys
import tokenize

FIGURE = re.compile(r"[0-9]+ ?/ ?[0-9]+ |seeds? [0-9]|[0-9]+ episodes|\b0\.[0-9]{2,3} (against|vs)")


def comment_lines(source: str) -> list[str]:
    lines = [t.string for t in tokenize.generate_tokens(io.StringIO(source).readline) if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            lines += (ast.get_docstring(node) or "").splitlines()
    return lines


if __name__ == "__main__":
    for path in sys.argv[1:]:
        lines = comment_lines(open(path).read())
        hits = [line for line in lines if FIGURE.search(line)]
        print(
            f"{path}: {len(hits)} of {len(lines)} comment and docstring lines ({100 * len(hits) / max(1, len(lines)):.1f} %)"
        )
        for line in hits:
            print(f"    {line.strip()}")
