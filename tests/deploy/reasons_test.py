#!/usr/bin/env python3
"""Every stable reason the engine and the server attach to an error is named
in server/README.md, the catalogue clients read: a reason added without its
line there fails here. Reasons are the string literals passed as the reason
of the status helpers (engine/common/status.h and the call sites' wrappers).

Usage: reasons_test.py SOURCE_DIR
"""

import pathlib
import re
import sys

# A reason is the first all-caps string literal passed to a status helper.
CALL = re.compile(
    r"\b(?:InvalidArgument|InvalidField|NotFound|FailedPrecondition|WithReason|BadField|BadRobot|"
    r"Aborted|ResourceExhausted|Unavailable|Unauthenticated|PermissionDenied|AlreadyExists|"
    r"SrdfError|MakeStatus)\s*\(\s*(?:[^\"();]*?,\s*)?\"([A-Z][A-Z0-9_]{2,})\"")


def main() -> int:
    root = pathlib.Path(sys.argv[1])
    readme = (root / "server" / "README.md").read_text()
    reasons: dict[str, set[str]] = {}
    for folder in ("engine", "server"):
        for source in sorted((root / folder).rglob("*.cc")):
            for match in CALL.finditer(source.read_text()):
                reasons.setdefault(match.group(1), set()).add(str(source.relative_to(root)))
    if len(reasons) < 50:
        print(f"only {len(reasons)} reasons found: the pattern no longer matches the code")
        return 1
    missing = sorted(r for r in reasons if f"`{r}`" not in readme)
    for reason in missing:
        print(f"{reason} ({', '.join(sorted(reasons[reason]))}) is not in server/README.md")
    print(f"{len(reasons)} reasons, {len(missing)} missing from server/README.md")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
