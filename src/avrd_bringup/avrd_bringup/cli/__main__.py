import sys

try:
    from . import main
except ImportError as exc:  # Ctrl-C while the CLI's own modules load: as in main(), "interrupted", no traceback
    cause: BaseException | None = exc
    for _ in range(20):  # the chain of causes, bounded
        if cause is None or isinstance(cause, KeyboardInterrupt):
            break
        cause = cause.__cause__ or cause.__context__
    if not isinstance(cause, KeyboardInterrupt):
        raise
    print("\navrd: interrupted", file=sys.stderr)
    raise SystemExit(1) from None

raise SystemExit(main())
