"""Build the NonConvexISMPC FMI 2.0 co-simulation FMU with pythonfmu.

Usage::

    python build_fmu.py [--out DIR] [--no-validate]
    python build_fmu.py --doc-table

writes ``DIR/NonConvexISMPC.fmu`` (default ``dist/``). The FMU's resources hold
the slave module ``nonconvex_ismpc_fmu_slave.py``, its modules (``SLAVE_MODULES``) and a copy of ``ismpc_core/``
renamed ``nonconvex_ismpc_core`` (the library uses relative imports only, which
is checked here), so a host needs only the third-party packages listed in
docs/fmu.md. Its ``documentation/index.html`` is generated from the ports
(``fmu_src/fmu_docs.py``). ``--doc-table`` rewrites the generated tables of
docs/fmu.md from the ports and prints them (no build).
"""

from __future__ import annotations

import argparse
import hashlib
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SLAVE = ROOT / "fmu_src" / "nonconvex_ismpc_fmu_slave.py"
#: Modules the slave imports, shipped next to it in resources/ (product-unique names)
SLAVE_MODULES = [ROOT / "fmu_src" / f"nonconvex_ismpc_fmu_{m}.py" for m in ("state", "ports", "inputs", "outputs")]
#: Renders the documentation (build time only)
DOC_GENERATOR = ROOT / "fmu_src" / "fmu_docs.py"
LIBRARY = ROOT / "ismpc_core"
PACKAGE = "nonconvex_ismpc_core"  # product-unique name of the library inside the FMU
MODEL = "NonConvexISMPC"
DOCS = ROOT / "docs" / "fmu.md"

_ABSOLUTE_IMPORT = re.compile(r"^\s*(from|import)\s+ismpc_core\b", re.MULTILINE)


def source_files() -> list[Path]:
    """Everything the FMU is built from (the slave, the library, the documentation and its sources)."""
    return [SLAVE, *SLAVE_MODULES, *sorted(LIBRARY.rglob("*.py")), DOC_GENERATOR, *([DOCS] if DOCS.exists() else [])]


def source_digest() -> str:
    """SHA-256 over the paths and contents of :func:`source_files` (hex)."""
    h = hashlib.sha256()
    for f in source_files():
        h.update(f.relative_to(ROOT).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def digest_file(fmu: Path) -> Path:
    """Sidecar ``<fmu>.source-sha256``: the :func:`source_digest` the FMU was built from."""
    return fmu.with_name(fmu.name + ".source-sha256")


def is_current(fmu: Path) -> bool:
    """True if ``fmu`` exists and was built by this script from the current sources."""
    side = digest_file(fmu)
    return fmu.is_file() and side.is_file() and side.read_text().strip() == source_digest()


def stage(dest: Path) -> Path:
    """Copy the slave and the renamed library into ``dest``; returns the slave's path there."""
    for f in sorted(LIBRARY.rglob("*.py")):
        if _ABSOLUTE_IMPORT.search(f.read_text(encoding="utf-8")):
            raise SystemExit(
                f"build_fmu: {f.relative_to(ROOT)} imports ismpc_core absolutely; the FMU renames the package "
                f"to {PACKAGE}, so the library must use relative imports"
            )
    shutil.copytree(LIBRARY, dest / PACKAGE, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copy2(SLAVE, dest / SLAVE.name)
    for module in SLAVE_MODULES:
        shutil.copy2(module, dest / module.name)
    return dest / SLAVE.name


def build(out_dir: str | Path) -> Path:
    """Build ``out_dir/NonConvexISMPC.fmu`` in a child process and return its path.

    pythonfmu imports the slave (and with it ``nonconvex_ismpc_core``) to write
    the model description and leaves it in ``sys.modules``; a separate process
    keeps that out of a caller that may load the FMU afterwards.
    """
    out_dir = Path(out_dir).resolve()
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--out", str(out_dir), "--no-validate"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu failed:\n{proc.stdout}{proc.stderr}")
    return out_dir / f"{MODEL}.fmu"


def build_here(out_dir: Path) -> Path:
    """Build ``out_dir/NonConvexISMPC.fmu`` in this process and return its path."""
    from pythonfmu import FmuBuilder

    sys.dont_write_bytecode = True  # keep __pycache__ out of the staging folder
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = source_digest()  # of the sources as staged below
    with tempfile.TemporaryDirectory(prefix="nonconvex_ismpc_fmu_") as tmp:
        staging = Path(tmp) / "src"
        staging.mkdir()
        slave = stage(staging)
        docs = Path(tmp) / "documentation"
        docs.mkdir()
        (docs / "index.html").write_text(documentation_html(), encoding="utf-8")
        fmu = FmuBuilder.build_FMU(
            slave,
            dest=out_dir,
            project_files=[staging / PACKAGE, *(staging / m.name for m in SLAVE_MODULES)],
            documentation_folder=docs,
            canGetAndSetFMUstate=True,
            canSerializeFMUstate=True,
        )
    fmu = Path(fmu)
    if fmu.name != f"{MODEL}.fmu":
        raise SystemExit(f"build_fmu: expected {MODEL}.fmu, pythonfmu wrote {fmu.name}")
    check_contents(fmu)
    digest_file(fmu).write_text(digest + "\n")
    return fmu


def check_contents(fmu: Path) -> None:
    """The archive carries the renamed library and no stray ``ismpc_core`` package."""
    names = zipfile.ZipFile(fmu).namelist()
    needed = [f"resources/{SLAVE.name}", *(f"resources/{m.name}" for m in SLAVE_MODULES),
              f"resources/{PACKAGE}/__init__.py", f"resources/{PACKAGE}/controller.py",
              "resources/slavemodule.txt", f"binaries/linux64/{MODEL}.so", "modelDescription.xml",
              "documentation/index.html"]
    missing = [n for n in needed if n not in names]
    if missing:
        raise SystemExit(f"build_fmu: {fmu} lacks {missing}")
    stray = [n for n in names if n.startswith("resources/ismpc_core/") or "__pycache__" in n]
    if stray:
        raise SystemExit(f"build_fmu: {fmu} contains {stray[:3]}")


def validate(fmu: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu)))


def documentation_html() -> str:
    """The FMU's documentation/index.html, from the ports and docs/fmu.md's prose sections."""
    from fmu_src import fmu_docs

    return fmu_docs.index_html(DOCS.read_text(encoding="utf-8"))


def update_doc_tables() -> str:
    """Rewrite docs/fmu.md's generated tables from the ports; returns them."""
    from fmu_src import fmu_docs

    text = DOCS.read_text(encoding="utf-8")
    new = fmu_docs.update_markdown(text)
    if new != text:
        DOCS.write_text(new, encoding="utf-8")
    return "\n\n".join(f"<!-- ports:{k} -->\n{v}" for k, v in fmu_docs.blocks().items())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", nargs="?", default=None, help="output folder (default dist/)")
    ap.add_argument("--out", "-o", dest="out_opt", default=None, help="output folder (default dist/)")
    ap.add_argument("--no-validate", action="store_true", help="skip `fmpy validate`")
    ap.add_argument("--doc-table", action="store_true",
                    help="rewrite docs/fmu.md's generated tables from the ports, print them, and do not build")
    args = ap.parse_args(argv)
    if args.doc_table:
        print(update_doc_tables())
        return 0
    out = Path(args.out_opt or args.out or ROOT / "dist")
    fmu = build_here(out)
    print(f"built {fmu}")
    if not args.no_validate:
        problems = validate(fmu)
        if problems:
            print("fmpy validate found problems:\n" + "\n".join(problems), file=sys.stderr)
            return 1
        print("fmpy validate: no problems found")
    return 0


if __name__ == "__main__":
    sys.exit(main())
