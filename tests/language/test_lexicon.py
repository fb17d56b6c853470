from lilac.language.lexicon import names_a_thing, singulars


def test_wordnet_knows_which_nouns_name_physical_things():
    for word in ("wheelbarrow", "teaspoon", "thumbtack", "stapler", "cactus", "sponge", "pebble"):
        assert names_a_thing(word), word
    for word in ("speed", "corner", "morning", "idea", "distance", "meeting"):
        assert not names_a_thing(word), word


def test_inflections_and_compounds_are_looked_up_as_wordnet_spells_them():
    assert singulars("boxes")[-1:] != ["boxes"] and "box" in singulars("boxes")
    for word in ("hammers", "knives", "benches", "mittens", "spinning_top", "hand_saw", "yo-yo"):
        assert names_a_thing(word), word


def test_body_parts_are_left_to_the_robot():
    # The only body on the desk is the robot's: "the fingertips" and "the knuckles" are its own.
    for word in ("fingertip", "knuckle", "palm"):
        assert not names_a_thing(word), word
    assert names_a_thing("nails")  # a body word that is also a thing keeps its thing senses


def test_a_plural_is_read_as_its_singular_unless_wordnet_lists_it_as_a_thing_of_its_own():
    assert not names_a_thing("steps") and not names_a_thing("knuckles")  # a step, not a staircase
    assert names_a_thing("pliers") and names_a_thing("tongs")
