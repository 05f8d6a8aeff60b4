"""Every module of the packages and of the benchmarks, and every public class, function and method
in them (and every ``__call__``: a plant's ``f(t, x, u, params)`` is one), has a docstring of
its own.

Read from the source (``ast``), so nothing is imported. Nested functions (closures), private
names and the other dunder methods are not checked; an override states what it does too,
rather than leaving the reader to find the base class. ``numpydoc lint``'s ``GL08`` would
check the same but also demands docstrings of closures and ``__post_init__``, so it is left out
of the numpydoc checks that ``tests/test_code_style.py`` runs, and this test does that part.
"""
import ast
import glob
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODULES = sorted([p for p in glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', '*', '*', '**',
                                                    '*.py'), recursive=True)
                  if os.path.basename(p) != 'setup.py']
                 + glob.glob(os.path.join(ROOT, 'benchmarks', '*.py'))
                 + glob.glob(os.path.join(ROOT, 'scripts', '*.py')))


def undocumented(source: str) -> list[str]:
    """``line name`` of every definition in ``source`` that the rule above wants documented
    and that has no docstring (``<module>`` for the module itself)."""
    tree = ast.parse(source)
    out = [] if ast.get_docstring(tree) else ['1 <module>']

    def visit(node, prefix: str) -> None:
        for n in ast.iter_child_nodes(node):
            if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                continue
            if n.name.startswith('_') and n.name != '__call__':
                continue
            if ast.get_docstring(n) is None:
                out.append(f'{n.lineno} {prefix}{n.name}')
            if isinstance(n, ast.ClassDef):
                visit(n, f'{prefix}{n.name}.')

    visit(tree, '')
    return out


def test_the_check_finds_what_it_looks_for():
    source = '''"""m."""
def f():
    def inner():
        pass
class C:
    """c."""
    def method(self):
        pass
    def _private(self):
        pass
    def __call__(self):
        pass
    def __len__(self):
        return 0
'''
    assert undocumented(source) == ['2 f', '7 C.method', '11 C.__call__']
    assert undocumented('x = 1\n') == ['1 <module>']


def test_every_module_class_function_and_method_has_a_docstring():
    assert len(MODULES) > 100, MODULES
    missing = []
    for path in MODULES:
        with open(path, encoding='utf-8') as fh:
            missing += [f'{os.path.relpath(path, ROOT)}:{m}' for m in undocumented(fh.read())]
    assert not missing, 'no docstring:\n' + '\n'.join(missing)
