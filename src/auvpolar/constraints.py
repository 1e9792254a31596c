"""The model's constraints beyond signs, evaluated at a scenario's parameters without SymPy.

spec.json's "model"."constraints" lists what the derivation could not prove by the parameters'
signs, as "<expression> > 0" in SymPy's plain syntax: today the leading principal minors of a
symbolic mass matrix M (positive definite by Sylvester's criterion). The C library checks the same
minors at run time (its status names the parameters); this module lets the scenario refuse them
first, for either backend. Only arithmetic of the parameters is read: + - * / ** and numbers.
"""
import ast
import math
import operator

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
           ast.Pow: operator.pow}


def _value(node, values, text):
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        a, b = _value(node.left, values, text), _value(node.right, values, text)
        try:
            return _BINARY[type(node.op)](a, b)
        except OverflowError:       # as the C's double: too large a magnitude is infinite
            return math.inf
        except ZeroDivisionError:
            return math.nan
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _value(node.operand, values, text)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in values:
        return float(values[node.id])
    raise ValueError(f"spec.json: model.constraints: {text!r} is not arithmetic of the model's parameters "
                     f"(at {ast.unparse(node)!r})")


def parse(text):
    """(expression node, the parameter names it reads in order of appearance) of "<expr> > 0"."""
    tree = ast.parse(text, mode="eval").body
    if not (isinstance(tree, ast.Compare) and len(tree.ops) == 1 and isinstance(tree.ops[0], ast.Gt)
            and isinstance(tree.comparators[0], ast.Constant) and tree.comparators[0].value == 0):
        raise ValueError(f"spec.json: model.constraints: {text!r} is not of the form '<expression> > 0'")
    names = list(dict.fromkeys(n.id for n in ast.walk(tree.left) if isinstance(n, ast.Name)))
    return tree.left, names


def first_violated(constraints, params):
    """(constraint text, its parameter names in declared order, its value) of the first constraint
    that params (name -> number) break, or None when all hold."""
    for text in constraints:
        expr, names = parse(text)
        value = _value(expr, params, text)
        if not value > 0:
            return text, [n for n in params if n in names], value
    return None
