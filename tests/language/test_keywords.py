from lilac.language.keywords import keys


def test_a_complaint_asks_for_the_opposite_of_what_it_names():
    assert keys("you went too far to the right") == {"left"}
    assert keys("way too high now") == {"down"}
    assert keys("too much to the left, go right") == {"right"}  # the complaint and the fix agree
    assert keys("you have rotated it too far clockwise") == {"twist", "counterclockwise"}
    assert keys("the hand is tipped too far down") == {"tilt", "up"}  # inside one, a verb's inflections count
    assert keys("that is too near") == {"forward"} and keys("much too far") == {"back"}


def test_what_is_no_complaint_keeps_its_words():
    assert keys("move it left too please") == {"left"}  # "too" as "also"
    assert keys("don't go too far left") == {"left"} and keys("not too far left") == {"left"}
    assert keys("you moved left too fast") == {"left"}  # a speed, not a position
    assert keys("the gripper closed too hard") == frozenset()
    assert keys("you dropped it, pick it up again") == {"up"}  # a description outside a complaint
    assert keys("the cup I am pointing at") == frozenset()
