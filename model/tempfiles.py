"""Nothing of torch's or PyG's is left in the temporary folder after a command.

Two things wrote there on every train, evaluate or plot: ``torch._dynamo`` (imported by an
optimiser's first step and by ``torch_geometric``) creates ``torchinductor_USER`` at import,
and ``torch_geometric`` renders each message-passing class's ``propagate`` (and
``edge_updater``) into a ``torch_geometric.*.py`` file it never removes. :func:`keep_clean`
(called by ``import model``, before torch is imported) points torch's cache at a folder of
this process, created only if torch asks for it, and removes both at exit.
"""

from __future__ import annotations

import atexit
import os
import secrets
import shutil
import sys
import tempfile

#: torch's cache folder variable (``torch._inductor.runtime.cache_dir_utils``).
CACHE_VARIABLE = "TORCHINDUCTOR_CACHE_DIR"

_registered = False


def keep_clean() -> None:
    """Route torch's cache to a private folder and remove it and PyG's files at exit (once)."""
    global _registered
    if _registered:
        return
    _registered = True
    if CACHE_VARIABLE not in os.environ:
        # not created here: torch makes it when it imports dynamo (an unguessable name,
        # so nobody else can have made it first); a command that never imports torch
        # leaves nothing at all
        private = os.path.join(
            tempfile.gettempdir(), f"ngsim-torch-{os.getpid()}-{secrets.token_hex(8)}"
        )
        os.environ[CACHE_VARIABLE] = private
        atexit.register(_remove_folder, private)
    atexit.register(remove_generated_modules)


def _remove_folder(path: str) -> None:
    """Remove the private cache folder if torch made it (never through a link)."""
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path, ignore_errors=True)


def remove_generated_modules() -> list[str]:
    """Delete the files PyG generated in the temporary folder for this process's modules.

    ``torch_geometric.template`` writes module ``NAME`` (``CLASSMODULE_CLASS_propagate``,
    for any message-passing class) to ``TEMP/NAME_XXXXXXXX.py`` and imports it: only such a
    file of a module of this process is removed. It is read only at import, which has
    happened, so the module stays usable. Returns the paths removed.
    """
    temp = os.path.realpath(tempfile.gettempdir())
    removed = []
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__file__", None)
        if not isinstance(path, str):
            continue
        base = os.path.basename(path)
        in_temp = os.path.dirname(os.path.realpath(path)) == temp
        if in_temp and base.startswith(name + "_") and base.endswith(".py"):
            try:
                os.unlink(path)
                removed.append(path)
            except OSError:
                pass
    return removed
