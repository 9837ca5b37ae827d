<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="thumb_pinch_closed" title="thumb precision pinch closed" category="two-step" taxonomy="pinch" object="" qr="12"/>
