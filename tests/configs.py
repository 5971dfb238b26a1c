"""Small experiment configs for tests, written as TOML text."""


def campaign_toml(name: str, seed: int, manipulators, objects, actions, repetitions: int = 1,
                  extra: str = "") -> str:
    """An experiment config of ``manipulators x objects x actions x repetitions`` trials;
    ``extra``: more sections (e.g. ``[noise]``), as TOML."""
    def names(values) -> str:
        return "[" + ", ".join(f'"{v}"' for v in values) + "]"

    return (f'[experiment]\nname = "{name}"\nseed = {seed}\n[campaign]\n'
            f"manipulators = {names(manipulators)}\nobjects = {names(objects)}\n"
            f"actions = {names(actions)}\nrepetitions = {repetitions}\n{extra}")
