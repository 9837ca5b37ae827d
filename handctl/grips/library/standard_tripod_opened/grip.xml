<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="standard_tripod_opened" title="standard tripod opened" category="two-step" taxonomy="tripod" object="" qr="13"/>
