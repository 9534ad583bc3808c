"""Write the app's OpenAPI document (``make openapi``): sorted keys, indent 2, trailing newline.

Usage: python scripts/export_openapi.py [PATH]   (default: openapi/openapi.json)
       python scripts/export_openapi.py --check  (exit 1 if the file is out of date)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from smoothpath.service.app import create_app  # noqa: E402


def render() -> str:
    return json.dumps(create_app().openapi(), sort_keys=True, indent=2) + "\n"


def main(argv: list[str]) -> int:
    check = "--check" in argv
    paths = [arg for arg in argv if arg != "--check"]
    target = Path(paths[0]) if paths else ROOT / "openapi" / "openapi.json"
    text = render()
    if check:
        if not target.is_file() or target.read_text(encoding="utf-8") != text:
            print(f"{target} is out of date: run make openapi", file=sys.stderr)
            return 1
        return 0
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(text, encoding="utf-8")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
