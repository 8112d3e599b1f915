"""The landing strategy's options, checked before anything flies (one InputError naming the
wrong one, exit 2)."""

from __future__ import annotations

from vlcli.errors import InputError


def parse_pairs(texts: list[str] | None, flag: str) -> dict[str, str]:
    pairs = {}
    for text in texts or []:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise InputError(f"{text!r}: expected NAME=VALUE", field=flag)
        pairs[key.strip()] = value.strip()
    return pairs


def controller_config(strategy: str, *, engage: str = "land", law: str | None = None,
                      servo: list[str] | None = None) -> dict:
    """The controller's config for ``strategy``; servo options given to another strategy, or
    a combination the strategy cannot fly, are refused here."""
    options = parse_pairs(servo, "--servo")
    if strategy != "servo":
        given = (["--law"] if law is not None else []) + (["--servo"] if options else [])
        if given:
            raise InputError(f"{' and '.join(given)}: only with --strategy servo (this is "
                             f"--strategy {strategy})", field=given[0])
        return {}
    if engage != "land":
        raise InputError("--strategy servo flies the landing itself: it needs --engage land "
                         "(with --engage auto the pilot's LAND lands, use --strategy precland)",
                         field="--engage")
    from vlcli.land.servo import LAWS, servo_config

    if law is not None:
        if law not in LAWS:
            raise InputError(f"{law!r} is not one of {', '.join(LAWS)}", field="--law")
        options["law"] = law

    servo_config(options)  # refuse bad values now
    return options
