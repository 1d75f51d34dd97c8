"""granfab.compiling: the compile notice shows exactly when numba would compile."""

import importlib

from granfab.compiling import cold, notice_if_cold


def test_the_notice_shows_on_a_cold_cache_only(tmp_path, monkeypatch, capsys):
    (tmp_path / "granfab_tiny_kernel.py").write_text(
        "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("granfab_tiny_kernel")
    assert cold(mod.f)
    assert notice_if_cold("the tiny kernel", 7, mod.f)
    assert capsys.readouterr().err == "granfab: compiling the tiny kernel (first use, about 7 s)\n"
    assert mod.f(1) == 2
    assert not cold(mod.f)  # compiled in this process
    mod = importlib.reload(mod)  # a fresh dispatcher: nothing compiled, but cached on disk
    assert not mod.f.signatures and not cold(mod.f)
    assert not notice_if_cold("the tiny kernel", 7, mod.f)
    assert capsys.readouterr().err == ""


def test_an_uncached_function_always_compiles():
    from numba import njit

    @njit
    def g(x):
        return x

    assert cold(g)
    g(1)
    assert not cold(g)
