"""The native module's type stubs (affcore/_native.pyi) name what the
module has, no more and no less, and the package ships them."""

import ast
from pathlib import Path

import affcore
from affcore import _native

STUBS = Path(affcore.__file__).with_name("_native.pyi")


def stub_names():
    tree = ast.parse(STUBS.read_text())
    module, network = set(), set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            module.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            module.add(node.target.id)
        elif isinstance(node, ast.ClassDef) and node.name == "Network":
            module.add(node.name)
            network = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
    return module, network


def test_the_stubs_match_the_module():
    module, network = stub_names()
    public = {n for n in dir(_native) if not n.startswith("_")} | {"__version__"}
    assert module == public
    methods = {n for n in dir(_native.Network) if not n.startswith("_")}
    assert network - {"__len__", "__eq__"} == methods
    assert Path(affcore.__file__).with_name("py.typed").exists()
