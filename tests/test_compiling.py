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


class _Module:
    """Stands for a generated driver module: only its file matters to the lock."""

    def __init__(self, path):
        self.__file__ = str(path)


def test_a_lock_held_by_a_live_process_makes_others_wait_and_a_dead_one_is_ignored(
        tmp_path, capsys):
    import subprocess
    import sys
    import threading

    from granfab.compiling import lock_path, locked, wait_for_compile

    mod = _Module(tmp_path / "granfab_drv_x.py")
    lock = lock_path(mod)
    assert lock == tmp_path / "granfab_drv_x.compiling"
    with locked(mod) as mine:  # nobody holds it: this process takes it
        assert mine and lock.read_text() == str(__import__("os").getpid())
        assert wait_for_compile(mod, "x") == 0.0  # never waits for itself
    assert not lock.exists()

    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock.write_text(str(other.pid))
        with locked(mod) as mine:
            assert not mine  # a live process compiles it
        assert lock.exists()
        threading.Timer(0.5, lock.unlink).start()  # the other process finishes its compile
        waited = wait_for_compile(mod, "the x driver")
        assert 0.3 < waited < 30.0
        assert "waiting for the x driver, being compiled by process" in capsys.readouterr().err
    finally:
        other.kill()
        other.wait()

    lock.write_text(str(other.pid))  # left behind by a process that died
    assert wait_for_compile(mod, "x") == 0.0
    with locked(mod) as mine:
        assert mine
    assert not lock.exists()


def test_a_background_process_compiles_a_driver_module_into_the_shared_cache(tmp_path):
    """What the demo does on a cold cache: a second process compiles a driver module, and a
    later process finds it compiled (numba's cache) instead of compiling it again."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, GRANFAB_KERNEL_DIR=str(tmp_path / "kernels"),
               NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    ask = ("from granfab.driver.background import CompileJob, is_cold; "
           "print(is_cold(CompileJob('frozen', 'explicit')))")

    def cold_now() -> str:
        return subprocess.run([sys.executable, "-c", ask], env=env, capture_output=True,
                              text=True, check=True).stdout.strip()

    assert cold_now() == "True"
    done = subprocess.run([sys.executable, "-m", "granfab.driver.background", "frozen:explicit"],
                          env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert cold_now() == "False"
    assert not list((tmp_path / "kernels").glob("*.compiling"))  # the lock went with it


def test_the_engine_notice_names_the_contact_law_whose_step_would_compile(monkeypatch, capsys):
    from granfab_dem import step
    from granfab_dem.contactlaw import contact_law
    from granfab_dem.lawstep import step_module

    import granfab.compiling as compiling

    asked = []
    monkeypatch.setattr(compiling, "cold", lambda d: asked.append(d) or True)
    assert compiling.engine_notice("hertz_mindlin")
    assert asked == [step_module(contact_law("hertz_mindlin")).advance]
    assert asked[0] is not step.advance  # the Hertz law has a step of its own
    assert "compiling the DEM engine (hertz_mindlin contacts)" in capsys.readouterr().err
    assert compiling.engine_notice()
    assert asked[-1] is step.advance
