<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="two_finger_trigger" title="two finger trigger" category="triple-step" taxonomy="" object="spray" qr="9"/>
