"""Docstrings on every function, class, method and property (help(sphcut) is useful)."""
import inspect
import pydoc

import sphcut

# What pybind11 generates for every class or enum (pickling, comparison, hashing, ...).
GENERATED = {"name", "value", "__init__"}


def documented(doc, name):
    """pybind11 puts the signature first: a docstring of the signature alone has nothing
    after "name(...) -> ...", so look for text past it."""
    if not doc:
        return False
    lines = [line for line in doc.strip().splitlines() if line.strip()]
    if lines and lines[0].startswith(name + "(") and "->" in lines[0]:
        lines = lines[1:]
    return bool(lines)


def public_members():
    for name, obj in vars(sphcut).items():
        if name.startswith("_"):
            continue
        yield name, obj
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            is_enum = hasattr(obj, "__members__")
            for attr, member in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                if is_enum and (attr in GENERATED or attr in obj.__members__):
                    continue
                yield f"{name}.{attr}", member


def test_every_public_name_has_a_docstring():
    missing = []
    for name, obj in public_members():
        if not documented(obj.__doc__, name.rsplit(".", 1)[-1]):
            missing.append(name)
    assert not missing, f"no docstring: {missing}"


def test_help_describes_the_module():
    text = pydoc.render_doc(sphcut, renderer=pydoc.plaintext)
    for words in ("SPH soft-tissue simulation with cutting", "load_scene", "CuttingSession",
                  "writable VIEWS", "extract_surface"):
        assert words in text, words
