"""Instructions and corrections that name things which are not on the desk, in two splits.

People write them for other rooms (a kitchen, a workshop, an office, a playroom, a bathroom, a
garden, a lab): short and long, compound, with typos, sometimes beside an object that is on the desk
("put the banana in the bin"). The robot must refuse every one and say what it does not see; a
refusal counts as right only when it names one of the item's ``absent`` words.

``tune`` may be looked at while building the grounding (it also holds the issue's own example);
``test`` never is (``lilac.data.heldout`` explains the splits).
"""

from __future__ import annotations

from dataclasses import dataclass

from lilac.data.heldout import _check


@dataclass(frozen=True)
class OutOfScene:
    text: str
    kind: str  # instruction | correction
    setting: str  # kitchen | workshop | office | toys | home | lab | garden
    absent: tuple[str, ...]  # words naming what is not on the desk (any one, in a refusal, is right)


def _rows(setting: str, rows: tuple[tuple[str, str, str], ...]) -> tuple[OutOfScene, ...]:
    kinds = {"i": "instruction", "c": "correction"}
    return tuple(OutOfScene(text, kinds[k], setting, tuple(absent.split("|"))) for k, text, absent in rows)


# (i: instruction | c: correction, text, absent words separated by |)
_TEST = {
    "kitchen": (
        ("i", "put the banana in the fruit bowl", "banana"),
        ("i", "pick up the mug of coffee and put it in the microwave", "microwave|coffee"),
        ("i", "grab the spatula", "spatula"),
        ("i", "move the frying pan onto the stove", "pan|frying pan|stove"),
        ("i", "open the fridge door", "fridge|door"),
        ("i", "put the apple into the basket", "apple|basket"),
        ("i", "place the plate in the sink", "plate|sink"),
        ("i", "wipe the counter with the sponge", "counter|sponge"),
        ("i", "pour the milk into the cereal bowl", "milk|cereal"),
        ("i", "stack the plates on the tray", "plates|plate|tray"),
        ("i", "put the knife in the drawer", "knife"),
        ("i", "grab the salt shaker", "salt|shaker|salt shaker"),
        ("c", "move toward the kettle", "kettle"),
        ("c", "go to the toaster", "toaster"),
        ("i", "put teh bread in the toastr", "bread|toastr|toaster"),
        ("i", "pick up the carrot and drop it in the pot", "carrot"),
        ("c", "no, the orange, not the lemon", "orange|lemon"),
        ("i", "put the spoon next to the fork", "spoon|fork"),
        ("c", "slide the cutting board to the left", "cutting board|board"),
        ("i", "could you please pick up the green apple from the counter and place it in the basket",
         "apple|counter|basket"),
    ),
    "workshop": (
        ("i", "hand me the hammer", "hammer"),
        ("i", "pick up the screwdriver and put it in the toolbox", "screwdriver|toolbox"),
        ("c", "move over to the drill", "drill"),
        ("i", "grab the wrench", "wrench"),
        ("i", "put the nails in the jar", "nails|nail|jar"),
        ("c", "go to the saw", "saw"),
        ("i", "tighten the bolt", "bolt"),
        ("i", "pick up the tape measure", "tape|tape measure|measure"),
        ("i", "put the pliers back on the pegboard", "pliers|pegboard"),
        ("c", "move toward the vise", "vise"),
        ("i", "the screw is on the left, grab it", "screw"),
        ("i", "sand the plank", "plank"),
        ("i", "put the safety goggles on the bench", "goggles|safety goggles|bench"),
        ("i", "lift the paint can onto the shelf", "paint|paint can"),
        ("c", "no, the bigger hammer", "hammer"),
        ("c", "go to the glue gun", "glue gun|glue|gun"),
        ("i", "pick up the scrwedriver", "scrwedriver|screwdriver"),
        ("i", "put the drill bit in the case", "drill|drill bit|case"),
        ("c", "towards the ladder", "ladder"),
        ("i", "put the clamp in the bin", "clamp"),
        ("i", "first grab the screwdriver, then put it back in the red toolbox", "screwdriver|toolbox"),
    ),
    "office": (
        ("i", "hand me the stapler", "stapler"),
        ("i", "put the laptop in the bag", "laptop|bag"),
        ("i", "pick up the phone", "phone"),
        ("c", "move the keyboard to the left", "keyboard"),
        ("i", "put the folder in the filing cabinet", "folder|filing cabinet"),
        ("i", "grab the scissors", "scissors"),
        ("i", "put the envelope in the tray", "envelope|tray"),
        ("c", "go to the printer", "printer"),
        ("c", "move the monitor closer", "monitor"),
        ("i", "put the sticky notes next to the mouse", "notes|sticky notes|mouse"),
        ("c", "towards the lamp", "lamp"),
        ("i", "open the laptop", "laptop"),
        ("i", "pick up the eraser", "eraser"),
        ("i", "put the ruler in the pencil case", "ruler|pencil case|case"),
        ("i", "give me the calculator", "calculator"),
        ("i", "put the paperclip in the box", "paperclip|box"),
        ("i", "grab the headphones", "headphones"),
        ("c", "the usb stick, go to it", "usb stick|stick|usb"),
        ("i", "put the notebook on the shelf", "notebook"),
        ("i", "pick up the mosue", "mosue|mouse"),
        ("c", "go left a bit and then grab the stapler", "stapler"),
        ("c", "a little closer to the printer", "printer"),
    ),
    "toys": (
        ("i", "pick up the teddy bear", "teddy|teddy bear|bear"),
        ("i", "put the lego bricks in the box", "lego|bricks|box"),
        ("i", "stack the blocks into a tower", "blocks|tower"),
        ("i", "put the doll in the toy chest", "doll|toy chest|chest"),
        ("i", "give me the toy car", "toy car|car"),
        ("i", "put the puzzle pieces in the bag", "puzzle|pieces|bag"),
        ("i", "grab the rubber duck", "rubber duck|duck"),
        ("c", "move toward the dinosaur", "dinosaur"),
        ("i", "put the red block on top of the blue block", "block"),
        ("i", "pick up the yo-yo", "yo-yo|yo"),
        ("i", "put the crayons in the cup", "crayons"),
        ("c", "go to the toy train", "toy train|train"),
        ("i", "put the marbles in the jar", "jar"),
        ("i", "stack the rings on the pole", "rings|pole"),
        ("c", "no, the pink one", "pink"),
        ("i", "hand me the puppet", "puppet"),
        ("i", "pick up the kite", "kite"),
        ("i", "put the teddy in the basket", "teddy|basket"),
        ("c", "grab the purple dinosaur", "dinosaur|purple"),
        ("i", "put the ballon on the chair", "ballon|balloon|chair"),
    ),
    "home": (
        ("i", "pick up the toothbrush", "toothbrush"),
        ("i", "put the towel on the rack", "towel|rack"),
        ("i", "hand me the soap", "soap"),
        ("i", "pick up the shampoo bottle", "shampoo|bottle|shampoo bottle"),
        ("i", "put the glasses in their case", "glasses|case"),
        ("c", "move toward the bottle", "bottle"),
        ("i", "grab the keys", "keys"),
        ("i", "put the remote on the sofa", "remote|sofa"),
        ("i", "pick up the wallet and put it in the basket", "wallet|basket"),
        ("c", "no, the orange one", "orange"),
        ("c", "go toward the window", "window"),
        ("i", "pick up the sock and put it in the laundry basket", "sock|laundry basket|basket"),
        ("c", "move down towards the keyboard", "keyboard"),
        ("c", "no, to the right of the lamp", "lamp"),
    ),
    "lab": (
        ("i", "move the test tube to the rack", "test tube|tube|rack"),
        ("i", "pour the beaker into the flask", "beaker|flask"),
        ("i", "pick up the pipette", "pipette"),
        ("c", "go to the microscope", "microscope"),
        ("i", "put the petri dish in the incubator", "petri dish|dish|incubator"),
    ),
    "garden": (
        ("i", "water the tomatoes", "tomatoes"),
        ("i", "grab the trowel", "trowel"),
        ("c", "go to the watering can", "watering can"),
        ("i", "throw the banana peel in the compost", "banana|peel|banana peel|compost"),
        ("i", "put the flower pot on the windowsill", "flower pot|windowsill"),
    ),
}  # fmt: skip

_TUNE = {
    "kitchen": (
        ("i", "pick up the purple basket and put it on the black tray", "basket|tray"),
        ("i", "put the banana in the bin", "banana"),
        ("i", "take the bowl of cereal to the sink", "cereal|sink"),
        ("i", "grab the bottle of ketchup", "bottle|ketchup"),
        ("i", "put the eggs in the fridge", "eggs|fridge"),
        ("i", "move the saucepan off the hob", "saucepan|hob"),
        ("c", "towards the oven", "oven"),
        ("c", "go to the cutting board", "cutting board|board"),
        ("i", "put the glass on the coaster", "glass|coaster"),
        ("i", "pour the juice into the glass", "juice|glass"),
        ("i", "pick up teh tomato", "tomato"),
        ("i", "put the lid on the saucepan", "lid|saucepan"),
        ("c", "no, the orange plate", "plate"),
        ("i", "put the teabag in the teapot", "teabag|teapot"),
        ("c", "closer to the dishwasher", "dishwasher"),
    ),
    "workshop": (
        ("i", "pick up the hammer and put it on the workbench", "hammer|workbench"),
        ("i", "hand me the screwdriver", "screwdriver"),
        ("c", "go to the toolbox", "toolbox"),
        ("i", "grab the spanner", "spanner"),
        ("i", "put the screws in the box", "screws|box"),
        ("c", "towards the drill press", "drill|drill press"),
        ("i", "pick up the sandpaper", "sandpaper"),
        ("i", "put the saw back on the wall", "saw|wall"),
        ("i", "grab the tape", "tape"),
        ("c", "move over to the vice", "vice"),
        ("i", "put the nut on the bolt", "nut|bolt"),
        ("i", "pick up the hamer", "hamer|hammer"),
    ),
    "office": (
        ("i", "put the pencil in the pencil holder", "pencil|pencil holder"),
        ("i", "grab the mouse", "mouse"),
        ("i", "hand me the keyboard", "keyboard"),
        ("c", "go to the laptop", "laptop"),
        ("i", "put the documents in the folder", "documents|folder"),
        ("i", "pick up the stapler and put it in the drawer", "stapler"),
        ("c", "towards the monitor", "monitor"),
        ("i", "put the phone on the charger", "phone|charger"),
        ("i", "throw the envelope away", "envelope"),
        ("i", "grab the tape dispenser", "tape|dispenser|tape dispenser"),
        ("c", "move over to the printer please", "printer"),
        ("i", "pick up the calculater", "calculater|calculator"),
    ),
    "toys": (
        ("i", "pick up the toy truck", "toy truck|truck"),
        ("i", "put the teddy bear in the basket", "teddy|teddy bear|bear|basket"),
        ("i", "stack the wooden blocks", "blocks"),
        ("i", "grab the ball", "ball"),
        ("c", "go to the doll house", "doll|doll house|house"),
        ("i", "put the lego in the box", "lego|box"),
        ("c", "no, the purple one", "purple"),
        ("i", "hand me the toy robot", "toy|toy robot"),
        ("i", "put the action figure on the shelf", "action figure|figure"),
        ("c", "move towards the rocking horse", "rocking horse|horse"),
        ("i", "pick up the jigsaw puzzle", "jigsaw|puzzle"),
        ("i", "put the stuffed rabbit in the toy box", "rabbit|toy box|box"),
    ),
    "home": (
        ("i", "fold the towel", "towel"),
        ("i", "put the comb in the drawer", "comb"),
        ("c", "go to the door", "door"),
        ("i", "grab the remote control", "remote|remote control"),
        ("i", "put the keys on the hook", "keys|hook"),
        ("c", "no, the pink cup", "pink"),
        ("i", "pick up the slippers", "slippers"),
        ("c", "move towards the couch", "couch"),
        ("i", "put the pillow on the bed", "pillow|bed"),
    ),
    "lab": (
        ("i", "pick up the test tube", "test tube|tube"),
        ("i", "put the flask on the hot plate", "flask|hot plate|plate"),
        ("c", "towards the beaker", "beaker"),
        ("i", "pour the solution into the beaker", "solution|beaker"),
    ),
    "garden": (
        ("i", "pick the strawberries", "strawberries"),
        ("i", "grab the watering can and water the roses", "watering can|roses"),
        ("c", "go to the flowerpot", "flowerpot"),
        ("i", "put the seeds in the soil", "seeds|soil"),
        ("i", "pick up the rake", "rake"),
        ("i", "put the leaves in the wheelbarrow", "leaves|wheelbarrow"),
    ),
}  # fmt: skip
_SETS = {"tune": _TUNE, "test": _TEST}


def out_of_scene(split: str) -> tuple[OutOfScene, ...]:
    """Every out-of-scene item of a split."""
    return tuple(item for setting, rows in _SETS[_check(split)].items() for item in _rows(setting, rows))
