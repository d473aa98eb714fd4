    <root BTCPP_format="4">
      <BehaviorTree ID="MainTree">
        <ThrowingAction name="thrower"/>
      </BehaviorTree>
    </root>
  
