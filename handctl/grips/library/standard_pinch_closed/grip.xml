<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="standard_pinch_closed" title="standard precision pinch closed" category="two-step" taxonomy="pinch" object="" qr="10"/>
